//! `rig-sim analyze uncertainty`: runs a Monte Carlo study (or one shard of it), or merges
//! shard files, and prints the summary. The shard file holds every sample, so a merge
//! recomputes exactly what the single run computes.

use super::analyze::{judgement_of, search_of};
use super::args::UncertaintyArgs;
use super::{load_model, resolve_setup};
use crate::analysis::boundary::{FastScan, Judgement};
use crate::analysis::mode::Mode;
use crate::analysis::uncertainty::summary::{CONFIDENCE, QuantileInterval, Summary, summarise};
use crate::analysis::uncertainty::{SampleResult, draw, run as run_samples, shard_range};
use crate::config::RigConfig;
use crate::plot;
use anyhow::{Context, bail, ensure};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// v3: each sample's boundary is the wheelset mode's (a gimbal-mode run never sets it), with
/// the gimbal's growth below it recorded apart. v2 files (a gimbal run that amplified could set
/// the boundary) and v1 files (the largest real part alone) are refused.
const FORMAT: &str = "rig-sim-uncertainty-shard-v3";
/// Bisection of each crossing stops below this, m/s.
const TOLERANCE_M_S: f64 = 1e-6;

/// What identifies a study: shards merge only when all of this is equal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Study {
    seed: u64,
    samples: u64,
    /// FNV-1a of the whole configuration (distributions included), hex.
    config_digest: String,
    setup: String,
    coefficients: String,
    scan_step_m_s: f64,
    hunting_amplification: f64,
    acceleration_m_s2: f64,
    /// `analysis.dwell-s`: the gimbal's growth below the boundary is judged over it.
    dwell_s: f64,
    keys: Vec<String>,
}

/// At most this many samples in one process (each is kept for the summary and the file).
const MAX_SAMPLES_PER_RUN: u64 = 10_000_000;

/// A shard file: the study, which part, and every sample of it.
#[derive(Debug, Serialize, Deserialize)]
struct ShardFile {
    format: String,
    study: Study,
    /// The `--below` the shard ran with (the merge's own `--below` wins).
    below_m_s: f64,
    shard: (u64, u64),
    first_index: u64,
    values: Vec<Vec<f64>>,
    hunting_boundary_m_s: Vec<Option<f64>>,
    first_crossing_m_s: Vec<Option<f64>>,
    islands: Vec<u32>,
    /// The mode whose run sets each sample's boundary.
    mode: Vec<Option<Mode>>,
    /// The gimbal mode's largest growth rate below each sample's boundary, 1/s.
    gimbal_peak_growth_below_per_s: Vec<Option<f64>>,
}

fn digest(config: &RigConfig) -> anyhow::Result<String> {
    let text = serde_json::to_string(config)?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    Ok(format!("{h:016x}"))
}

pub fn run(a: &UncertaintyArgs) -> anyhow::Result<()> {
    let (study, results, below_m_s) = if a.merge.is_empty() {
        simulate(a)?
    } else {
        merge(&a.merge)?
    };
    let below_m_s = a.below.unwrap_or(below_m_s);
    let held = Judgement {
        acceleration_m_s2: study.acceleration_m_s2,
        amplification: study.hunting_amplification,
        dwell_s: study.dwell_s,
    }
    .constant_speed_growth_per_s();
    let summary = summarise(&study.keys, &results, below_m_s, held);
    if a.json {
        let islands: u64 = results.iter().map(|r| u64::from(r.islands)).sum();
        let value = serde_json::json!({
            "study": study,
            "islands_below_boundary": islands,
            "summary": summary,
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        print_table(&study, &summary)?;
    }
    if let Some(path) = &a.svg {
        std::fs::write(path, plot::uncertainty_svg(&summary, &study.setup))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

fn simulate(a: &UncertaintyArgs) -> anyhow::Result<(Study, Vec<SampleResult>, f64)> {
    let (config, model) = load_model(&a.model)?;
    ensure!(
        !config.uncertainty.parameter.is_empty(),
        "the config varies no parameter: add [[uncertainty.parameter]] tables (docs/model.md, \"Uncertainty\")"
    );
    let varied = draw::compile(&config)?;
    if a.setup.gear_ratio.is_some() || a.setup.omega.is_some() {
        ensure!(
            !varied.iter().any(|v| v.key == "gimbal.gear-ratio"),
            "--gear-ratio/--omega would override the drawn gimbal.gear-ratio: drop one of them"
        );
    }
    let search = search_of(&config);
    let judgement: Judgement = judgement_of(&config);
    let scan = FastScan {
        min_m_s: search.min_m_s,
        max_m_s: search.max_m_s,
        step_m_s: a.scan_step,
        tolerance_m_s: TOLERANCE_M_S,
    };
    let setup = resolve_setup(&config, &a.setup);
    let study = Study {
        seed: a.seed,
        samples: a.samples,
        config_digest: digest(&config)?,
        setup: setup.describe(),
        coefficients: model.set.name().to_string(),
        scan_step_m_s: a.scan_step,
        hunting_amplification: judgement.amplification,
        acceleration_m_s2: judgement.acceleration_m_s2,
        dwell_s: judgement.dwell_s,
        keys: varied.iter().map(|v| v.key.clone()).collect(),
    };
    let below_m_s = a.below.unwrap_or(config.uncertainty.below_m_s);
    let (k, n) = a.shard.unwrap_or((1, 1));
    let indices = shard_range(a.samples, k, n);
    ensure!(
        indices.end - indices.start <= MAX_SAMPLES_PER_RUN,
        "{} samples in one run: at most {MAX_SAMPLES_PER_RUN} (every sample is kept); split the study with --shard K/N",
        indices.end - indices.start
    );
    let first_index = indices.start;
    let setup_of = |c: &RigConfig| resolve_setup(c, &a.setup);
    // The samples are drawn from the config with the command line's coefficient set.
    let mut base = config;
    if let Some(set) = a.model.coefficients {
        base.model.coefficients = set;
    }
    let started = std::time::Instant::now();
    let count = indices.end - indices.start;
    let results = run_samples(
        &base, &varied, &setup_of, &scan, &judgement, a.seed, indices,
    )?;
    let elapsed_s = started.elapsed().as_secs_f64();
    eprintln!(
        "uncertainty: {count} samples (shard {k}/{n} of {}) in {elapsed_s:.2} s, {:.0} samples/s on {} threads",
        a.samples,
        count as f64 / elapsed_s,
        rayon::current_num_threads()
    );
    if let Some(path) = &a.out {
        let file = ShardFile {
            format: FORMAT.into(),
            study: study.clone(),
            below_m_s,
            shard: (k, n),
            first_index,
            values: results.iter().map(|r| r.values.clone()).collect(),
            hunting_boundary_m_s: results.iter().map(|r| r.hunting_boundary_m_s).collect(),
            first_crossing_m_s: results.iter().map(|r| r.first_crossing_m_s).collect(),
            islands: results.iter().map(|r| r.islands).collect(),
            mode: results.iter().map(|r| r.mode).collect(),
            gimbal_peak_growth_below_per_s: results
                .iter()
                .map(|r| r.gimbal_peak_growth_below_per_s)
                .collect(),
        };
        let out = std::io::BufWriter::new(
            std::fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))?,
        );
        serde_json::to_writer(out, &file)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok((study, results, below_m_s))
}

fn read_shard(path: &Path) -> anyhow::Result<ShardFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let file: ShardFile = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a shard file of `analyze uncertainty --out`",
            path.display()
        )
    })?;
    ensure!(
        file.format == FORMAT,
        "{}: format {:?}, expected {FORMAT:?}",
        path.display(),
        file.format
    );
    let count = file.values.len();
    ensure!(
        file.hunting_boundary_m_s.len() == count
            && file.first_crossing_m_s.len() == count
            && file.islands.len() == count
            && file.mode.len() == count
            && file.gimbal_peak_growth_below_per_s.len() == count
            && file.values.iter().all(|v| v.len() == file.study.keys.len()),
        "{}: its sample columns differ in length",
        path.display()
    );
    let (k, n) = file.shard;
    ensure!(
        n >= 1
            && (1..=n).contains(&k)
            && shard_range(file.study.samples, k, n)
                == (file.first_index..file.first_index + count as u64),
        "{}: shard {k}/{n} of {} samples should hold samples {:?}, it holds {} from {}",
        path.display(),
        file.study.samples,
        shard_range(file.study.samples, k.max(1), n.max(1)),
        count,
        file.first_index
    );
    Ok(file)
}

fn merge(paths: &[std::path::PathBuf]) -> anyhow::Result<(Study, Vec<SampleResult>, f64)> {
    let mut shards = Vec::with_capacity(paths.len());
    for path in paths {
        shards.push((path, read_shard(path)?));
    }
    let (first_path, first) = &shards[0];
    let study = first.study.clone();
    let below_m_s = first.below_m_s;
    let n = first.shard.1;
    for (path, s) in &shards[1..] {
        if s.study != study || s.shard.1 != n {
            bail!(
                "{} and {} belong to different studies (seed, samples, config, setup, scan step or shard count differ)",
                first_path.display(),
                path.display()
            );
        }
    }
    shards.sort_by_key(|(_, s)| s.shard.0);
    for (expected, (path, s)) in (1..=n).zip(&shards) {
        if s.shard.0 != expected {
            bail!(
                "shard {expected}/{n} is missing or given twice (found {} at {})",
                s.shard.0,
                path.display()
            );
        }
    }
    ensure!(
        shards.len() as u64 == n,
        "{} shard files for a study of {n} shards",
        shards.len()
    );
    let mut results = Vec::with_capacity(study.samples as usize);
    for (_, s) in shards {
        let columns = s
            .hunting_boundary_m_s
            .into_iter()
            .zip(s.first_crossing_m_s)
            .zip(s.islands)
            .zip(s.mode)
            .zip(s.gimbal_peak_growth_below_per_s);
        for (values, ((((hunting_boundary_m_s, first_crossing_m_s), islands), mode), gimbal)) in
            s.values.into_iter().zip(columns)
        {
            results.push(SampleResult {
                values,
                hunting_boundary_m_s,
                first_crossing_m_s,
                islands,
                mode,
                gimbal_peak_growth_below_per_s: gimbal,
            });
        }
    }
    Ok((study, results, below_m_s))
}

fn print_table(study: &Study, s: &Summary) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let show = |x: Option<f64>| x.map_or("above range".to_string(), |v| format!("{v:.4} m/s"));
    writeln!(
        out,
        "{} samples (seed {}), {}, {} coefficients, linear model; hunting boundary (amplification {}x at {} m/s^2)",
        s.samples,
        study.seed,
        study.setup,
        study.coefficients,
        study.hunting_amplification,
        study.acceleration_m_s2
    )?;
    let interval = |q: &QuantileInterval| {
        format!(
            "[{} .. {}]",
            q.low_m_s.map_or("above".into(), |v| format!("{v:.4}")),
            q.high_m_s.map_or("above".into(), |v| format!("{v:.4}"))
        )
    };
    for ((p, q), ci) in s.quantiles.iter().zip(&s.quantile_intervals) {
        writeln!(
            out,
            "  {:>5.1} %  {}  {} ({:.0} % bootstrap)",
            p * 100.0,
            show(*q),
            interval(ci),
            CONFIDENCE * 100.0
        )?;
    }
    writeln!(
        out,
        "  mean {}  sd {}",
        show(s.mean_m_s),
        s.sd_m_s.map_or("-".into(), |v| format!("{v:.4} m/s"))
    )?;
    writeln!(
        out,
        "  share below {} m/s: {:.4} ({} of {}); no boundary in the searched range: {}",
        s.below_m_s,
        s.share_below,
        (s.share_below * s.samples as f64).round(),
        s.samples,
        s.histogram.none
    )?;
    writeln!(
        out,
        "by mode (the body whose own unstable run sets each boundary){}:",
        if s.multimodal {
            ": multimodal, each mode's quantiles apart"
        } else {
            ""
        }
    )?;
    for m in &s.by_mode {
        let q = |p: f64| {
            m.quantiles
                .iter()
                .find(|q| (q.fraction - p).abs() < 1e-12)
                .map_or("-".to_string(), |q| {
                    format!("{} {}", show(q.speed_m_s), interval(q))
                })
        };
        writeln!(
            out,
            "  {:<19} {:>6.2} % ({} samples){}",
            m.mode.name(),
            m.share * 100.0,
            m.samples,
            if m.samples > 0 {
                format!("; 5 % {}, 50 % {}, 95 % {}", q(0.05), q(0.5), q(0.95))
            } else {
                String::new()
            }
        )?;
    }
    let g = &s.gimbal_growth_below;
    writeln!(
        out,
        "gimbal-mode growth below the boundary (judged apart, never the boundary): unstable in {} of {} samples, {} of them growing past x{} in {} s when held at its peak (rate >= {:.5} 1/s){}",
        g.unstable,
        s.samples,
        g.over_dwell_threshold,
        study.hunting_amplification,
        study.dwell_s,
        g.threshold_per_s,
        g.max_per_s
            .map_or(String::new(), |m| format!("; largest {m:.5} 1/s"))
    )?;
    writeln!(
        out,
        "sensitivity (Spearman rank correlation with the boundary):"
    )?;
    for r in &s.sensitivity {
        writeln!(out, "  {:>+7.4}  {}", r.spearman, r.key)?;
    }
    Ok(())
}
