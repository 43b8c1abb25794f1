//! The `facetlod` command line (see `facetlod --help`).
fn main() {
    println!("facetlod: skeleton");
}
