use super::*;
use crate::chain::{load_chain, ChainSource};
use crate::config::Preset;
use crate::engine::bake_chain;
use crate::progress::NoProgress;

/// A quick grid: the preview's 8 camera distances, one light, two observers, a 96-pixel viewport
/// (every view: per-view values need them all).
fn settings(per_view: bool) -> BakeSettings {
    BakeSettings {
        lights: vec![100.0],
        observer_distances: vec![0.5, 1.0],
        viewport_height: 96,
        per_view,
        ..Preset::Preview.settings()
    }
}

fn part_file(s: &BakeSettings, part: Part, chain: &crate::chain::Chain) -> PartFile {
    let (cut, indices) = part_settings(s, part).unwrap();
    let baked = bake_chain("demo", chain, &cut, [7; 32], 0, &NoProgress).unwrap();
    PartFile {
        part,
        cameras: s.camera_distances.clone(),
        indices,
        table: baked.bytes,
        probabilities: baked.probabilities,
        per_view: baked.per_view,
    }
}

#[test]
fn part_numbers_are_read_as_k_of_n() {
    assert_eq!(Part::parse("2/3").unwrap(), Part { k: 2, n: 3 });
    assert_eq!(Part::parse(" 1 / 1 ").unwrap(), Part { k: 1, n: 1 });
    for bad in ["0/3", "4/3", "3", "a/b", "1/0", "-1/2", ""] {
        assert!(matches!(Part::parse(bad), Err(PartError::Spec(_))), "{bad}");
    }
    let p = part_output(Path::new("out/bunny.facetlod"), Part { k: 2, n: 5 });
    assert_eq!(p, Path::new("out/bunny.part-2-of-5.facetlod-part"));
}

#[test]
fn the_shares_cover_every_distance_once_and_balance_the_estimated_time() {
    for s in [Preset::Default.settings(), Preset::Preview.settings()] {
        let m = s.camera_distances.len();
        let seconds: Vec<f64> = cost::estimate(&s, 5, 4, 1, cost::DEFAULT_REFINE_RATE)
            .distances
            .iter()
            .map(|d| d.cpu_seconds())
            .collect();
        let total: f64 = seconds.iter().sum();
        let largest = seconds.iter().copied().fold(0.0, f64::max);
        for n in 1..=m as u32 {
            let shares: Vec<Vec<usize>> =
                (1..=n).map(|k| share(&s, Part { k, n }).unwrap()).collect();
            let mut all: Vec<usize> = shares.iter().flatten().copied().collect();
            all.sort_unstable();
            assert_eq!(all, (0..m).collect::<Vec<_>>(), "n = {n}");
            // Longest-processing-time first is within 4/3 of the best split, which is at least
            // the mean part and the largest distance (Graham's bound; 1e-9 for the sums).
            let longest = shares
                .iter()
                .map(|sh| sh.iter().map(|&i| seconds[i]).sum::<f64>())
                .fold(0.0, f64::max);
            let bound = 4.0 / 3.0 * (total / f64::from(n)).max(largest);
            assert!(
                longest <= bound + 1e-9,
                "n = {n}: longest part {longest} s > {bound} s"
            );
        }
    }
    let s = Preset::Default.settings();
    let m = s.camera_distances.len();
    assert!(matches!(
        share(
            &s,
            Part {
                k: 1,
                n: m as u32 + 1
            }
        ),
        Err(PartError::TooMany { .. })
    ));
}

#[test]
fn merged_parts_are_the_whole_bake_byte_for_byte() {
    let chain = load_chain(&ChainSource::Demo, &Default::default()).unwrap();
    for per_view in [false, true] {
        let s = settings(per_view);
        let whole = bake_chain("demo", &chain, &s, [7; 32], 0, &NoProgress).unwrap();
        for n in [1, 2, 3, 5] {
            // In reverse order: the merge does not depend on the order of its inputs.
            let parts: Vec<(PathBuf, PartFile)> = (1..=n)
                .rev()
                .map(|k| {
                    let f = part_file(&s, Part { k, n }, &chain);
                    let path = PathBuf::from(format!("part{k}"));
                    let read = PartFile::from_bytes(&f.to_bytes(), &path).unwrap();
                    assert_eq!(read, f, "the file format round-trips");
                    (path, read)
                })
                .collect();
            let merged = merge(&parts).unwrap();
            assert!(merged == whole.bytes, "n = {n}, per-view {per_view}");
        }
    }
}

#[test]
fn incomplete_or_mixed_sets_of_parts_are_refused() {
    let chain = load_chain(&ChainSource::Demo, &Default::default()).unwrap();
    let s = settings(false);
    let p = |k, n| {
        (
            PathBuf::from(format!("p{k}")),
            part_file(&s, Part { k, n }, &chain),
        )
    };
    let (a, b, c) = (p(1, 3), p(2, 3), p(3, 3));
    let missing = merge(&[a.clone(), c.clone()]).unwrap_err().to_string();
    assert!(missing.contains("part 2/3 is missing"), "{missing}");
    let twice = merge(&[a.clone(), a.clone(), b.clone()])
        .unwrap_err()
        .to_string();
    assert!(twice.contains("given twice"), "{twice}");
    let other = p(2, 2);
    let split = merge(&[a.clone(), other]).unwrap_err().to_string();
    assert!(split.contains("another split"), "{split}");
    let mut s2 = s.clone();
    s2.alpha *= 1.5;
    let foreign = (
        PathBuf::from("q2"),
        part_file(&s2, Part { k: 2, n: 3 }, &chain),
    );
    let bake = merge(&[a, foreign, c]).unwrap_err().to_string();
    assert!(bake.contains("another bake"), "{bake}");
    assert!(matches!(merge(&[]), Err(PartError::Empty)));
}

#[test]
fn damaged_part_files_are_errors_not_panics() {
    let chain = load_chain(&ChainSource::Demo, &Default::default()).unwrap();
    let mut s = settings(true);
    s.camera_distances.truncate(2);
    let bytes = part_file(&s, Part { k: 1, n: 2 }, &chain).to_bytes();
    let path = Path::new("p");
    for len in 0..bytes.len() {
        assert!(
            PartFile::from_bytes(&bytes[..len], path).is_err(),
            "{len} bytes"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(PartFile::from_bytes(&longer, path).is_err());
    let mut wrong = bytes;
    wrong[0] ^= 1;
    let e = PartFile::from_bytes(&wrong, path).unwrap_err().to_string();
    assert!(e.contains("no FLODPART magic"), "{e}");
}
