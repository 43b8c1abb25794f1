//! The `facetlod` command line: `bake`, `inspect`, `select`, `tune`, `signal` (see
//! `docs/cli.md`). [`run`] parses the arguments and runs one command; `main.rs` only prints its
//! error as one line and sets the exit code, so tests can call [`run`] directly.

/// `println!`/`print!` for command output that treat a closed standard output (`facetlod inspect
/// t | head`) as the end of the command, the way Unix tools do, instead of panicking; any other
/// write error is reported on standard error with exit status 1.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::stdout_result(::std::io::Write::write_fmt(
            &mut ::std::io::stdout().lock(),
            format_args!("{}\n", format_args!($($arg)*)),
        ))
    };
}

/// [`outln!`] without the newline.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::stdout_result(::std::io::Write::write_fmt(
            &mut ::std::io::stdout().lock(),
            format_args!($($arg)*),
        ))
    };
}

/// Ends the process quietly when standard output was closed by its reader (`BrokenPipe`), and
/// with a one-line error for any other failure to write it.
#[doc(hidden)]
pub fn stdout_result(result: std::io::Result<()>) {
    if let Err(e) = result {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("facetlod: error: writing to standard output: {e}");
        std::process::exit(1);
    }
}

mod bake;
mod batch;
mod chain;
mod check;
mod display;
mod export;
// Some plotting helpers serve only the figure examples (`examples/`, which include this file).
#[allow(dead_code)]
mod figure;
mod inspect;
mod lods;
mod mask;
mod merge;
mod report;
mod select;
mod signal;
mod tune;

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use facetlod_bake::config::RawConfig;

const ABOUT: &str = "Perceptual LOD tables: bake how visible each LOD's faceting is (Qu & Meyer's \
                     metric) and choose LODs from them";

const EXAMPLES: &str = "\
Examples:
  facetlod bake                                   # the built-in cylinder demo -> facetlod-demo.facetlod
  facetlod bake bunny.glb --lod bunny-0.5.glb --lod bunny-0.1.glb --preset preview
  facetlod bake bunny.glb --generate-lods 0.5,0.25,0.1,0.03 -o bunny.facetlod
  facetlod bake models/ --output-dir tables/ --jobs 2
  facetlod bake --manifest examples/manifest.toml --config examples/bake.toml
  facetlod inspect bunny.facetlod
  facetlod select bunny.facetlod --light 100 --observer 0.5 --distance 12 --threshold 0.25
  facetlod tune bunny.facetlod --threshold 0.1,0.25,0.5 --plot tune.png
  facetlod report bunny.facetlod -o bunny.html
  facetlod export bunny.facetlod --format unity --threshold 0.25 -o bunny-lods.yaml
  facetlod lods bunny.glb --at 8,16,32,64 --threshold 0.25 --out-dir lods/
  facetlod signal bunny.glb --lod bunny-0.1.glb --view 3 --distance 4 --out-dir signal/
  facetlod mask bunny.glb --lod bunny-0.1.glb --distance 8 --out-dir mask/
  facetlod bake bunny.glb -l bunny-0.1.glb --part 2/3 && facetlod merge bunny.part-*-of-3.facetlod-part -o bunny.facetlod";

/// The `facetlod` command line.
#[derive(Debug, Parser)]
#[command(name = "facetlod", version, about = ABOUT, after_help = EXAMPLES)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Bake LOD visibility tables (with no model: the built-in cylinder demo).
    #[command(after_help = bake::EXAMPLES, allow_negative_numbers = true)]
    Bake(BakeArgs),
    /// Show a table's header, settings, axes, LODs and probabilities.
    #[command(after_help = inspect::EXAMPLES, allow_negative_numbers = true)]
    Inspect(inspect::InspectArgs),
    /// Choose an LOD for one query, exactly as the runtime crate does.
    #[command(after_help = select::EXAMPLES, allow_negative_numbers = true)]
    Select(select::SelectArgs),
    /// Threshold tuning: switch distances, triangles drawn, a plot, a triangle budget.
    #[command(after_help = tune::EXAMPLES, allow_negative_numbers = true)]
    Tune(tune::TuneArgs),
    /// Switch distances for an engine: Unity, Unreal, Godot, Bevy, three.js, glTF, JSON, CSV.
    #[command(after_help = export::EXAMPLES, allow_negative_numbers = true)]
    Export(export::ExportArgs),
    /// One self-contained HTML page about a table: summary, plots, LOD map, per-view spread.
    #[command(after_help = report::EXAMPLES, allow_negative_numbers = true)]
    Report(report::ReportArgs),
    /// Generate LODs perceptually: the coarsest simplification invisible at each distance.
    #[command(after_help = lods::EXAMPLES, allow_negative_numbers = true)]
    Lods(lods::LodsArgs),
    /// The lowest noise-texture contrast that hides an LOD's faceting at a distance (Qu & Meyer §4).
    #[command(after_help = mask::EXAMPLES, allow_negative_numbers = true)]
    Mask(mask::MaskArgs),
    /// Join the part files of `bake --part K/N` into the whole bake's table.
    #[command(after_help = merge::EXAMPLES)]
    Merge(merge::MergeArgs),
    /// Render one view of a model and an LOD and write the faceting signal's pictures.
    #[command(after_help = signal::EXAMPLES, allow_negative_numbers = true)]
    Signal(signal::SignalArgs),
}

/// `--part K/N`.
fn parse_part(text: &str) -> Result<facetlod_bake::parts::Part, String> {
    facetlod_bake::parts::Part::parse(text).map_err(|e| e.to_string())
}

/// `facetlod bake`.
#[derive(Debug, Args)]
#[command(
    mut_arg("jobs", |a| a.help("Worker threads (default: one per core). The table is \
        byte-identical whatever the count")),
    mut_arg("quiet", |a| a.help("No progress output; only errors and the final summary line per \
        model"))
)]
pub struct BakeArgs {
    /// Model files (.glb/.gltf) and directories of models. None: the built-in demo.
    #[arg(value_name = "MODEL|DIR")]
    pub inputs: Vec<PathBuf>,
    /// An LOD file of the (single) model, finest first; repeat for each LOD.
    #[arg(short, long = "lod", value_name = "FILE")]
    pub lods: Vec<PathBuf>,
    /// Generate LODs with meshoptimizer at these triangle ratios (e.g. 0.5,0.25,0.1,0.03).
    #[arg(
        long,
        value_name = "RATIOS",
        value_delimiter = ',',
        conflicts_with = "lods"
    )]
    pub generate_lods: Option<Vec<f64>>,
    /// A separate reference ("gold standard") model; default: LOD 0 is the reference.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// A manifest TOML listing models with their LODs (repeatable).
    #[arg(short, long = "manifest", value_name = "FILE")]
    pub manifests: Vec<PathBuf>,
    /// A bake config TOML (keys as in docs/bake.md); flags override it.
    #[arg(short, long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The output table (with exactly one model). Default: `<output-dir>/<model>.facetlod`.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Where tables go (default: the current directory).
    #[arg(long, value_name = "DIR")]
    pub output_dir: Option<PathBuf>,
    /// Rebake even when the table's content hash says nothing changed.
    #[arg(short, long)]
    pub force: bool,
    /// Print the effective settings as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Also write an HTML report beside each table (`NAME.html`: τ = 0.25, L = 100 cd/m²,
    /// d = 0.5 m; `facetlod report` for other settings).
    #[arg(long)]
    pub report: bool,
    /// How the LODs a bake generates (--generate-lods, or a model without LODs) are written
    /// beside the table: NAME_LOD1.glb … (files), or one NAME_lods.glb with NAME_LODn nodes or
    /// MSFT_lod.
    #[arg(long, value_enum, value_name = "HOW", default_value_t = facetlod_bake::generate::pack::Pack::Files)]
    pub pack: facetlod_bake::generate::pack::Pack,
    /// Bake only part K of N of the camera distances (e.g. 2/3) into
    /// `<table>.part-K-of-N.facetlod-part`; `facetlod merge` joins all N into the table, byte for
    /// byte the whole bake's (for farms: a Slurm array, a Kubernetes Indexed Job, Ray).
    #[arg(long, value_name = "K/N", value_parser = parse_part, conflicts_with = "report")]
    pub part: Option<facetlod_bake::parts::Part>,
    /// Stop at the first model that fails (default: bake every model, fail at the end).
    #[arg(long)]
    pub fail_fast: bool,
    /// Also write one JSON record per model (paths, content hash, status, seconds, message)
    /// to FILE, for build systems.
    #[arg(long, value_name = "FILE")]
    pub summary_json: Option<PathBuf>,
    /// Memory limit: a bake renders fewer views at once to stay under it, streams the largest
    /// windows one LOD at a time (same bytes, slower), and refuses to start when its smallest
    /// estimate is over it (e.g. 2G, 512M; `none`: no limit). Default: 3/4 of the RAM.
    #[arg(long, value_name = "SIZE", help_heading = "Input limits")]
    pub max_memory: Option<String>,
    /// Threads, progress, what loading may read, and the settings.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The run flags of `bake`, `lods` and `mask`, declared once: `--jobs` and `--quiet`, what
/// loading may read ([`LoadArgs`]) and the settings ([`RawConfig`]). A command whose help says
/// more about `--jobs` or `--quiet` rewords their help line with `#[command(mut_arg(..))]`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Worker threads (default: one per core); the output is byte-identical whatever the count.
    #[arg(short, long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Only the final lines.
    #[arg(short, long)]
    pub quiet: bool,
    /// What loading may read.
    #[command(flatten)]
    pub load: LoadArgs,
    /// Settings.
    #[command(flatten)]
    pub settings: RawConfig,
}

impl RunArgs {
    /// `--jobs`, refused over [`bake::MAX_JOBS`] threads; `None` (or 0): one per core.
    pub fn jobs(&self) -> anyhow::Result<Option<usize>> {
        if let Some(n) = self.jobs.filter(|&n| n > bake::MAX_JOBS) {
            anyhow::bail!("--jobs {n} is more than {} threads", bake::MAX_JOBS);
        }
        Ok(self.jobs)
    }
}

/// What loading a model may read (`docs/reliability.md`); not part of the table's content hash.
#[derive(Clone, Debug, Args)]
#[command(next_help_heading = "Input limits")]
pub struct LoadArgs {
    /// Read buffer and image URIs that leave the model's folder (`..`, absolute paths, `file:`
    /// URIs, symbolic links to elsewhere). Only for trusted assets.
    #[arg(long)]
    pub allow_external_uris: bool,
    /// Largest texture width and height in texels, checked before decoding.
    #[arg(long, value_name = "PX", default_value_t = facetlod_bake::scene::options::DEFAULT_MAX_IMAGE_SIDE)]
    pub max_image_size: u32,
}

impl LoadArgs {
    /// The validated options.
    pub fn options(&self) -> anyhow::Result<facetlod_bake::scene::LoadOptions> {
        if self.max_image_size == 0 {
            anyhow::bail!("--max-image-size 0 must be at least 1");
        }
        Ok(facetlod_bake::scene::LoadOptions {
            allow_external_uris: self.allow_external_uris,
            max_image_side: self.max_image_size,
            ..Default::default()
        })
    }
}

/// Parses `args` (including the program name) and runs the command. Errors carry the whole
/// context in one line (`{:#}`); `--help` and `--version` print and return `Ok`.
pub fn run<I, T>(args: I) -> anyhow::Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let args: Vec<OsString> = args.into_iter().map(Into::into).collect();
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                out!("{e}");
                return Ok(());
            }
            if let Some(hint) = spaced_list(&args, &e) {
                anyhow::bail!("{hint} (see `facetlod --help`)");
            }
            // clap's message ends with a usage hint and a help line; keep what comes before
            // them on one line (a message ending in `:` lists the missing arguments below it).
            let text = e.to_string();
            let message: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .filter(|l| !l.is_empty())
                .collect();
            // Long values (a 100 kB argument) are cut to 80 characters with `…`.
            let message = message
                .join(" ")
                .split(' ')
                .map(facetlod_bake::scene::uri::shortened)
                .collect::<Vec<_>>()
                .join(" ");
            let message = message.trim_start_matches("error: ");
            let message = if message.is_empty() {
                "invalid arguments"
            } else {
                message
            };
            anyhow::bail!("{message} (see `facetlod --help`)");
        }
    };
    match cli.command {
        Command::Bake(a) => bake::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Select(a) => select::run(a),
        Command::Tune(a) => tune::run(a),
        Command::Export(a) => export::run(a),
        Command::Lods(a) => lods::run(a),
        Command::Mask(a) => mask::run(a),
        Command::Report(a) => report::run(a),
        Command::Signal(a) => signal::run(a),
        Command::Merge(a) => merge::run(a),
    }
}

/// For `--view-dir 0 0 1` (a list option given its values apart, which clap reports as
/// "unexpected argument '0' found"): the line saying the form is one comma-separated argument.
fn spaced_list(args: &[OsString], e: &clap::Error) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    use clap::CommandFactory;
    if e.kind() != ErrorKind::UnknownArgument {
        return None;
    }
    let Some(ContextValue::String(unexpected)) = e.get(ContextKind::InvalidArg) else {
        return None;
    };
    let words: Vec<String> = args
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let cli = Cli::command();
    let sub = cli.find_subcommand(words.get(1)?)?;
    let number = |w: &str| w.parse::<f64>().is_ok();
    for (i, w) in words.iter().enumerate().skip(2) {
        let Some(long) = w.strip_prefix("--") else {
            continue;
        };
        let Some(arg) = sub
            .get_arguments()
            .find(|a| a.get_long() == Some(long) && a.get_value_delimiter() == Some(','))
        else {
            continue;
        };
        // The option's first value, then the numbers that should have followed it after commas.
        let rest: Vec<&String> = words[i + 1..]
            .iter()
            .take_while(|v| number(v.as_str()) && !v.contains(','))
            .collect();
        if rest.len() < 2 || rest[1] != unexpected {
            continue;
        }
        let form = arg
            .get_value_names()
            .and_then(|n| n.first())
            .map_or("A,B,..".to_string(), |n| n.to_string());
        let joined: Vec<&str> = rest.iter().map(|v| v.as_str()).collect();
        return Some(format!(
            "{w} takes its values as one comma-separated argument, {form} (e.g. `{w} {}`), not \
             `{w} {}`",
            joined.join(","),
            joined.join(" ")
        ));
    }
    None
}

/// The longest run of characters without a space or quote that an error line keeps whole; a
/// longer one (a 100,000-character URI or node name) keeps its first and last characters.
const LONG_WORD: usize = 240;

/// `line` (an error or a warning) with every run of more than [`LONG_WORD`] characters (not spaces, quotes, brackets or
/// commas) cut to its first 160 and last 40 characters around `…`: a hostile name cannot make a
/// message of 100 kB, and the end of a path (its extension) stays readable.
pub(crate) fn shorten_long_words(line: &str) -> String {
    let breaks = |c: char| c.is_whitespace() || "\"'`()[]{},;".contains(c);
    let mut out = String::with_capacity(line.len().min(4096));
    let mut word: Vec<char> = Vec::new();
    let flush = |word: &mut Vec<char>, out: &mut String| {
        if word.len() > LONG_WORD {
            out.extend(&word[..160]);
            out.push('…');
            out.extend(&word[word.len() - 40..]);
        } else {
            out.extend(word.iter());
        }
        word.clear();
    };
    for c in line.chars() {
        if breaks(c) {
            flush(&mut word, &mut out);
            out.push(c);
        } else {
            word.push(c);
        }
    }
    flush(&mut word, &mut out);
    out
}

/// The selector of a table file's bytes ([`read_table_file`]); errors name the file.
pub(crate) fn open_selector<'a>(
    bytes: &'a [u8],
    path: &std::path::Path,
) -> anyhow::Result<facetlod_runtime::Selector<'a>> {
    facetlod_runtime::Selector::open(bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Reads a table file; errors name the file, and a model given instead of a table (a `.glb`, an
/// `.obj`, …) is named as one, with the command that bakes it.
pub(crate) fn read_table_file(path: &std::path::Path) -> anyhow::Result<Vec<u8>> {
    use facetlod_bake::scene::format::{self, FileKind};
    let not_a_table = || -> Option<anyhow::Error> {
        if !path.is_file() {
            return None;
        }
        let name = path.display().to_string();
        let bake = |what: &str| {
            if path.extension().is_some_and(|e| e == "facetlod") {
                return anyhow::anyhow!(
                    "{name}: {what} under a table's name, not a facetlod table: give it a .glb \
                     name and `facetlod bake` it"
                );
            }
            // `bake` writes into the current directory unless told otherwise.
            let table = format!("{}.facetlod", facetlod_bake::scene::file_stem(path));
            anyhow::anyhow!(
                "{name}: {what}, not a facetlod table: bake it first (`facetlod bake {name}` \
                 writes {}), then give that table",
                facetlod_bake::scene::uri::shortened(&table)
            )
        };
        match format::sniff(&format::read_head(path), &name)? {
            FileKind::Table => None,
            FileKind::Gltf => Some(bake("a glTF model")),
            FileKind::OtherModel(f) => Some(anyhow::anyhow!(
                "{name}: {} model, not a facetlod table: facetlod bakes glTF 2.0 models; {}, \
                 then `facetlod bake` it",
                format::with_article(f),
                format::conversion_hint(f, &name)
            )),
        }
    };
    let bytes = facetlod_tables::read_file(path).map_err(|e| {
        not_a_table()
            .unwrap_or_else(|| anyhow::anyhow!("{}: cannot read the table: {e}", path.display()))
    })?;
    if let Err(e) = facetlod_tables::Table::open(&bytes) {
        return Err(not_a_table().unwrap_or_else(|| anyhow::anyhow!("{}: {e}", path.display())));
    }
    Ok(bytes)
}

/// On Ctrl-C, SIGTERM or SIGHUP: remove the table being written (if any) and exit with 130,
/// the shell's code for an interrupted command. Tables already renamed into place stay.
fn handle_interrupts() {
    let installed = ctrlc::set_handler(|| {
        let removed = facetlod_bake::write::remove_live_temporaries();
        let detail = match removed.as_slice() {
            [] => String::new(),
            files => format!(
                "; removed {}",
                files
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        eprintln!("\nfacetlod: interrupted{detail}");
        std::process::exit(130);
    });
    if let Err(e) = installed {
        eprintln!(
            "facetlod: warning: no interrupt handler ({e}); a killed bake may leave a .tmp file"
        );
    }
}

/// The error and its causes on one line, like `{:#}`, but a cause whose text the line already
/// holds is left out: the library errors put their source in their own message too
/// (`x.gltf: invalid glTF JSON: expected value at line 1 column 1`), which `{:#}` would print
/// twice.
pub(crate) fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

fn main() -> ExitCode {
    handle_interrupts();
    match run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("facetlod: error: {}", shorten_long_words(&one_line(&e)));
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn an_error_line_names_each_cause_once() {
        let e = facetlod_bake::scene::load_bytes(b"garbage", "x.gltf", None).unwrap_err();
        let line = one_line(&anyhow::Error::from(e).context("loading"));
        assert_eq!(line.matches("expected value").count(), 1, "{line}");
        assert!(
            line.starts_with("loading: x.gltf: invalid glTF JSON"),
            "{line}"
        );
    }

    #[test]
    fn long_words_are_cut_and_short_ones_kept() {
        let long = format!("{}.bin", "a".repeat(100_000));
        let line = shorten_long_words(&format!("x.gltf: buffer 0 (uri \"{long}\"): missing"));
        assert!(line.len() < 400, "{}", line.len());
        assert!(line.starts_with("x.gltf: buffer 0 (uri \"aaa"), "{line}");
        assert!(line.ends_with("aaa.bin\"): missing"), "{line}");
        let path = format!("/{}/model.glb", "d".repeat(200));
        assert_eq!(shorten_long_words(&path), path);
    }

    #[test]
    fn the_cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn flags_map_onto_config_keys() {
        let cli = Cli::try_parse_from([
            "facetlod",
            "bake",
            "--preset",
            "preview",
            "--lights",
            "1,10",
            "--samples",
            "3",
            "--views",
            "0,5",
            "--masking=false",
        ])
        .unwrap();
        let Command::Bake(b) = cli.command else {
            panic!("not bake")
        };
        let s = b.run.settings.resolve().unwrap();
        assert_eq!(s.lights, vec![1.0, 10.0]);
        assert_eq!(s.samples, 3);
        assert_eq!(s.views, vec![0, 5]);
        assert!(!s.masking);
        assert_eq!(s.viewport_height, 360);
    }
}
