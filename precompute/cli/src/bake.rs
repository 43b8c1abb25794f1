//! `facetlod bake`: expand the inputs into jobs, bake each (continuing past failures), draw
//! progress, print a summary per model and report every failure at the end.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::BakeArgs;
use crate::batch::{refuse_summary_over_an_input, Counts, Once, Record};
use facetlod_bake::bake::batch::{self, BatchRequest, Layers};
use facetlod_bake::bake::hash::hex;
use facetlod_bake::bake::{self, BakeOptions, BakeOutcome, BakeReport, Progress};
use facetlod_bake::config::RawConfig;
use facetlod_bake::engine::{cost, memory};

pub(super) const EXAMPLES: &str = "\
Examples:
  facetlod bake                                   # built-in cylinder demo -> ./facetlod-demo.facetlod
  facetlod bake bunny.glb -l bunny-0.5.glb -l bunny-0.25.glb --preset preview
  facetlod bake bunny.glb --generate-lods 0.5,0.25,0.1,0.03 -o tables/bunny.facetlod
  facetlod bake assets/models/ --output-dir tables/   # NAME-0.5.glb / NAME_LOD1.glb are LODs of NAME.glb
  facetlod bake --manifest examples/manifest.toml --jobs 2
  facetlod bake bunny.glb -l bunny-0.1.glb --config examples/bake.toml --samples 1
  facetlod bake --preset preview --print-config > my-bake.toml";

/// The most worker threads `--jobs` takes (more than any machine's cores; a million threads
/// would exhaust the process before the bake starts).
pub(crate) const MAX_JOBS: usize = 1024;

/// Progress as an `indicatif` bar (terminal), plain lines (pipes, logs) or nothing (`--quiet`).
pub(crate) enum Reporter {
    Bar(Mutex<Option<ProgressBar>>),
    Plain {
        total: AtomicU64,
        done: AtomicU64,
        last_decile: AtomicU64,
        job: Mutex<String>,
    },
    Quiet,
}

impl Reporter {
    pub(crate) fn new(quiet: bool) -> Self {
        if quiet {
            Reporter::Quiet
        } else if std::io::stderr().is_terminal() {
            Reporter::Bar(Mutex::new(None))
        } else {
            Reporter::Plain {
                total: AtomicU64::new(0),
                done: AtomicU64::new(0),
                last_decile: AtomicU64::new(0),
                job: Mutex::new(String::new()),
            }
        }
    }
}

impl Reporter {
    /// One line on stderr, above the bar when one is drawn; nothing with `--quiet`.
    fn line(&self, text: &str) {
        let text = &crate::shorten_long_words(text);
        match self {
            Reporter::Bar(bar) => match lock(bar).as_ref() {
                Some(pb) => pb.println(text),
                None => eprintln!("{text}"),
            },
            Reporter::Plain { .. } => eprintln!("{text}"),
            Reporter::Quiet => {}
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Progress for Reporter {
    fn begin(&self, job: &str, total: u64) {
        match self {
            Reporter::Bar(bar) => {
                let pb = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
                let style = ProgressStyle::with_template(
                    "{prefix:.bold} [{bar:30}] {percent:>3}% {msg} (ETA {eta})",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> ");
                pb.set_style(style);
                pb.set_prefix(job.to_string());
                pb.enable_steady_tick(Duration::from_millis(200));
                *lock(bar) = Some(pb);
            }
            Reporter::Plain {
                total: t,
                done,
                last_decile,
                job: j,
            } => {
                t.store(total.max(1), Ordering::Relaxed);
                done.store(0, Ordering::Relaxed);
                last_decile.store(0, Ordering::Relaxed);
                *lock(j) = job.to_string();
                eprintln!("{job}: baking");
            }
            Reporter::Quiet => {}
        }
    }

    fn advance(&self, amount: u64, what: &str) {
        match self {
            Reporter::Bar(bar) => {
                if let Some(pb) = lock(bar).as_ref() {
                    pb.set_message(what.to_string());
                    pb.inc(amount);
                }
            }
            Reporter::Plain {
                total,
                done,
                last_decile,
                job,
            } => {
                let d = done.fetch_add(amount, Ordering::Relaxed) + amount;
                let decile = d * 10 / total.load(Ordering::Relaxed).max(1);
                if last_decile.fetch_max(decile, Ordering::Relaxed) < decile {
                    eprintln!("{}: {:>3}% ({what})", lock(job), decile * 10);
                }
            }
            Reporter::Quiet => {}
        }
    }

    fn note(&self, message: &str) {
        self.line(&format!("warning: {message}"));
    }

    fn info(&self, message: &str) {
        self.line(message);
    }

    fn estimated(&self, job: &str, estimate: &cost::TimeEstimate, peak_memory: Option<u64>) {
        let memory = peak_memory
            .map(|m| format!(", peak memory about {}", memory::human(m)))
            .unwrap_or_default();
        let threads = estimate.threads;
        let pace = match estimate.rates {
            cost::Rates::Probed(_) => "at the pace a probe measured on this machine",
            cost::Rates::Default(_) => "of an idle machine",
        };
        self.line(&format!(
            "{job}: estimated {} on {threads} thread{} {pace}{memory}",
            cost::human(estimate.wall()),
            if threads == 1 { "" } else { "s" }
        ));
    }

    fn end(&self) {
        if let Reporter::Bar(bar) = self {
            if let Some(pb) = lock(bar).take() {
                pb.finish_and_clear();
            }
        }
    }
}

fn secs(d: Duration) -> String {
    format!("{:.2} s", d.as_secs_f64())
}

/// What a bake that wrote a table prints: the full report, or one line with `--quiet`; with
/// what it generated, or the note that no LODs were needed.
fn print_outcome(r: &BakeReport, jobs: usize, quiet: bool) {
    if let Some(why) = &r.no_lods_needed {
        outln!(
            "{}: no LODs needed ({why}): wrote {} with LOD 0 alone (the runtime always draws it)",
            r.name,
            r.output.display()
        );
        return;
    }
    if quiet {
        outln!("{}: wrote {}", r.name, r.output.display());
    } else {
        print_report(r, jobs);
    }
    if !r.lod_files.is_empty() {
        let files: Vec<String> = r
            .lod_files
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        outln!("  wrote the generated LODs: {}", files.join(", "));
        if let (Some(how), false) = (&r.generated, quiet) {
            outln!("  {how} (recorded in each file's asset.extras.facetlod)");
        }
    }
}

fn print_report(r: &BakeReport, jobs: usize) {
    outln!(
        "{}: wrote {} ({} bytes; {} cells × {} LODs, {} views)",
        r.name,
        r.output.display(),
        r.bytes,
        r.cells,
        r.lods.len(),
        r.views
    );
    outln!(
        "  {:<4} {:<28} {:>10}  {:>17}",
        "LOD",
        "name",
        "triangles",
        "visibility range"
    );
    for (i, l) in r.lods.iter().enumerate() {
        outln!(
            "  {:<4} {:<28} {:>10}  {:>7.4} .. {:<7.4}",
            i,
            l.name,
            l.triangles,
            l.min,
            l.max
        );
    }
    let t = &r.timings;
    let peak = match peak_rss() {
        Some(rss) => format!(", peak RSS {}", memory::human(rss)),
        None => String::new(),
    };
    outln!(
        "  memory: estimated peak {}{peak}",
        memory::human(r.memory_estimate)
    );
    if !r.streamed.is_empty() {
        let list: Vec<String> = r
            .streamed
            .iter()
            .map(|(d, st)| {
                format!(
                    "D = {d} ({} of {} filters stored)",
                    st.stored_filters, r.cells
                )
            })
            .collect();
        outln!(
            "  streamed one LOD at a time to fit the memory limit (same bytes, slower): {}",
            list.join(", ")
        );
    }
    outln!(
        "  time {} wall on {jobs} thread{} (estimated {}: probe {}, rendering {}, refinement {}, \
         metric {}): load {}, BVH {}, rendering {}, edge refinement {}, metric {}, writing {}; \
         {:.1} M rays ({:.1} M refining {} edge pixels, {}{} to all samples)",
        secs(t.total),
        if jobs == 1 { "" } else { "s" },
        cost::human(r.time_estimate),
        secs(r.phase_estimates[0]),
        secs(r.phase_estimates[1]),
        secs(r.phase_estimates[2]),
        secs(r.phase_estimates[3]),
        secs(t.load),
        secs(t.bvh),
        secs(t.render),
        secs(t.refine),
        secs(t.metric),
        secs(t.write),
        r.rays as f64 / 1e6,
        r.refinement.rays as f64 / 1e6,
        r.refinement.pixels,
        if r.refinement.exact_pixels > 0 {
            format!("{} exact, ", r.refinement.exact_pixels)
        } else {
            String::new()
        },
        r.refinement.full_pixels
    );
    let m = &t.metric_stages;
    if !m.total().is_zero() {
        outln!(
            "  metric, thread time: references {}, faceting signals {}, forward FFTs {}, CSF \
             cells (multiply, inverse FFT, psychometric function) {}, aggregation (pooling) {}",
            secs(m.reference),
            secs(m.signal),
            secs(m.forward),
            secs(m.filter),
            secs(m.aggregate)
        );
    }
}

/// This process's peak resident memory so far (Linux `VmHWM`), if known.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

pub(super) fn run(a: BakeArgs) -> anyhow::Result<()> {
    let file = match &a.config {
        Some(path) => RawConfig::from_file(path)?,
        None => RawConfig::default(),
    };
    let layers = Layers {
        file,
        flags: a.run.settings.clone(),
    };
    if a.print_config {
        let s = layers.file.overlay(&layers.flags)?.resolve()?;
        out!("{}", s.to_toml()?);
        return Ok(());
    }
    if let Some(r) = &a.generate_lods {
        if let Some(bad) = r
            .iter()
            .find(|x| !(x.is_finite() && **x > 0.0 && **x < 1.0))
        {
            anyhow::bail!("--generate-lods: ratio {bad} is not in (0, 1)");
        }
    }
    let request = BatchRequest {
        inputs: a.inputs.clone(),
        lods: a.lods.clone(),
        generate_lods: a.generate_lods.clone(),
        reference: a.reference.clone(),
        manifests: a.manifests.clone(),
        output: a.output.clone(),
        output_dir: a.output_dir.clone(),
    };
    let requested = a.run.jobs()?;
    let jobs = batch::expand(&request, &layers)?;
    let threads = match requested {
        Some(0) | None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        Some(n) => n,
    };
    let max_memory = match a.max_memory.as_deref().map(str::trim) {
        None => memory::default_limit(),
        Some(n) if n.eq_ignore_ascii_case("none") => None,
        Some(text) => {
            Some(memory::parse_size(text).map_err(|e| anyhow::anyhow!("--max-memory: {e}"))?)
        }
    };
    let opts = BakeOptions {
        jobs: threads,
        force: a.force,
        load: a.run.load.options()?,
        max_memory,
        pack: a.pack,
        part: a.part,
    };
    let reporter = Reporter::new(a.run.quiet);
    let total = jobs.len();
    if let Some(path) = &a.summary_json {
        refuse_summary_over_an_input(path, &jobs)?;
    }
    let batch_start = Instant::now();
    let mut records: Vec<Record> = Vec::with_capacity(total);
    let mut failures: Vec<(String, String)> = Vec::new();
    for job in jobs {
        if a.fail_fast && !failures.is_empty() {
            records.push(Record::not_attempted(&job));
            continue;
        }
        let job = match job {
            Ok(j) => j,
            Err((name, e)) => {
                if total > 1 {
                    eprintln!("facetlod: {name}: {e}");
                }
                records.push(Record::failed_to_start(&name, e.to_string()));
                failures.push((name, e.to_string()));
                continue;
            }
        };
        let t0 = Instant::now();
        let progress = Once::new(&reporter);
        let outcome = bake::bake(&job, &opts, &progress);
        let mut record = Record::of(&job, &outcome, progress.warnings());
        let written = match outcome {
            Ok(BakeOutcome::Skipped { output, hash }) => {
                outln!(
                    "{}: unchanged (content hash {}…), kept {} (--force rebakes)",
                    job.name,
                    &hex(&hash)[..16],
                    output.display()
                );
                Some(output)
            }
            Ok(BakeOutcome::Baked(report)) => {
                print_outcome(&report, threads, a.run.quiet);
                Some(report.output)
            }
            Err(e) => {
                reporter.end();
                // The error and its causes on one line, as `main` prints them.
                let e = crate::one_line(&anyhow::Error::from(e));
                if total > 1 {
                    eprintln!("facetlod: {}: {e}", job.name);
                }
                record.message = Some(e.clone());
                failures.push((job.name.clone(), e));
                None
            }
        };
        if let (true, Some(table)) = (a.report, written) {
            if let Err(e) = crate::report::write_default(&table) {
                let e = format!("report: {e:#}");
                eprintln!("facetlod: {}: {e}", job.name);
                record.fail(e.clone());
                failures.push((job.name.clone(), e));
            }
        }
        record.seconds = (t0.elapsed().as_secs_f64() * 1000.0).round() / 1000.0;
        records.push(record);
    }
    finish(&a, records, failures, batch_start)
}

/// The end of a run: the closing summary, `--summary-json`, and the exit status (one model's
/// own error, or the list of failures).
fn finish(
    a: &BakeArgs,
    records: Vec<Record>,
    mut failures: Vec<(String, String)>,
    batch_start: Instant,
) -> anyhow::Result<()> {
    let total = records.len();
    let counts = Counts::of(&records);
    if total > 1 {
        outln!(
            "summary: {} ({} models, {:.1} s)",
            counts.words(),
            total,
            batch_start.elapsed().as_secs_f64()
        );
    }
    if let Some(path) = &a.summary_json {
        let json = serde_json::json!({
            "facetlod": env!("CARGO_PKG_VERSION"),
            "counts": counts,
            "assets": records,
        });
        let text = serde_json::to_string_pretty(&json)? + "\n";
        facetlod_bake::write::write_atomic(path, text.as_bytes())?;
    }
    if total == 1 {
        if let Some((_, e)) = failures.pop() {
            // One model: its own error is the one line (it names the file).
            anyhow::bail!("{e}");
        }
    }
    if !failures.is_empty() {
        if failures.len() > 1 {
            eprintln!("failed:");
            for (name, e) in &failures {
                eprintln!("  {name}: {e}");
            }
        }
        let names: Vec<&str> = failures.iter().map(|(n, _)| n.as_str()).collect();
        let stopped = match counts.not_attempted {
            0 => String::new(),
            n => format!(" (--fail-fast: {n} not attempted)"),
        };
        anyhow::bail!(
            "{} of {total} model{} failed: {}{stopped}",
            failures.len(),
            if total == 1 { "" } else { "s" },
            names.join(", ")
        );
    }
    Ok(())
}
