//! `cdpm reproduce`: every figure and table of the paper in one command — Figs. 5–6 (error
//! regions), the Sec. VI experiment on the simulated planar robot (Tables I–II, Figs. 7–8)
//! and the cable-model check (elastic catenary) — into a folder with a README.md and a
//! results.json.

use std::path::{Path, PathBuf};

use cdpm_analysis::catenary::scan::{self, PlanarScan};
use cdpm_analysis::catenary::{self, CableProperties, Span};
use cdpm_analysis::statics;
use clap::Args;
use nalgebra::Vector3;
use serde::Serialize;

use crate::commands::fuse::{self, FuseArgs, FuseReport, PaperResults as _};
use crate::commands::regions::{self, RegionsArgs, RegionsReport};
use crate::commands::simulate::{self, ErrorModel, SimulateArgs};
use crate::error::{CliError, LogError, UsageError, print_stdout};
use cdpm_core::Method as Estimator;
use cdpm_log::robot;

/// Help text after the options.
pub const AFTER_HELP: &str = "\
Writes into DIR: fig5_regions.svg, fig6_closeup.svg, regions.json (Figs. 5-6), \
fig7_8_trajectory.svg (Figs. 7-8, seed --seed), README.md (what is simulated, the tables, \
links to the figures) and results.json (every number); every figure also as PNG. The simulated logs go to a temporary \
folder and are not kept.

Exit codes:
  0  success
  1  a file could not be written
  2  usage error";

/// Arguments of `cdpm reproduce`.
#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// Output folder (created if needed).
    #[arg(long, value_name = "DIR", default_value = "docs/reproduce")]
    pub out: PathBuf,
    /// Seed of the experiment shown in the table and the figure.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Further seeds (seed, seed+1, …) for the spread of the experiment's numbers.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Samples per simulated run (100 Hz).
    #[arg(long, default_value_t = 6000)]
    pub samples: u64,
    /// Period of the slow (quasi-static) Lissajous trajectory (s).
    #[arg(long, default_value_t = 60.0)]
    pub period: f64,
    /// Grid points per axis of Fig. 5.
    #[arg(long, default_value_t = 5)]
    pub grid: usize,
    /// Step of the catenary scan over the workspace (m).
    #[arg(long, default_value_t = 0.01)]
    pub catenary_step: f64,
}

impl ReproduceArgs {
    /// The defaults, writing into `out`.
    pub fn defaults(out: PathBuf) -> Self {
        ReproduceArgs {
            out,
            seed: 1,
            seeds: 10,
            samples: 6000,
            period: 60.0,
            grid: 5,
            catenary_step: 0.01,
        }
    }
}

/// rms / max \[cm\] of one estimator in one run: raw (Table I) and aligned (Table II).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Row {
    pub estimator: &'static str,
    pub raw_rms_cm: f64,
    pub raw_max_cm: f64,
    pub aligned_rms_cm: f64,
    pub aligned_max_cm: f64,
    /// The paper's numbers (Table I rms, max; Table II rms, max).
    pub paper_cm: [f64; 4],
}

/// The experiment: the shown seed and the spread over seeds.
#[derive(Debug, Clone, Serialize)]
pub struct Experiment {
    pub seed: u64,
    pub samples: u64,
    pub period_s: f64,
    pub error_model: ErrorModel,
    pub matched: u64,
    pub table: Vec<Row>,
    /// Seeds `seed..seed+seeds`: mean of each estimator's numbers.
    pub seeds: u64,
    pub mean_over_seeds: Vec<Row>,
    /// Seeds where the fusion's rms is ≤ the lengths-only rms: raw, aligned.
    pub fusion_beats_lengths_raw: u64,
    pub fusion_beats_lengths_aligned: u64,
}

/// One row of the catenary check.
#[derive(Debug, Clone, Serialize)]
pub struct CatenaryRow {
    pub case: String,
    /// Minimum tension \[N\] (the floor of the scan, or the tension of the case).
    pub tension_n: f64,
    pub angle_error_deg: f64,
    pub length_error_mm: f64,
    pub elongation_mm: f64,
    pub sag_mm: Option<f64>,
    pub pose: Option<[f64; 2]>,
}

/// The cable-model check.
#[derive(Debug, Clone, Serialize)]
pub struct CatenaryCheck {
    pub paper_cable: String,
    pub paper_rows: Vec<CatenaryRow>,
    /// Stretch at 10 N over the longest cable of the workspace \[mm\].
    pub stretch_10n_mm: f64,
    pub cogiro_cable: String,
    pub cogiro_rows: Vec<CatenaryRow>,
}

/// results.json.
#[derive(Debug, Clone, Serialize)]
pub struct Results {
    pub regions: RegionsReport,
    pub experiment: Experiment,
    pub catenary: CatenaryCheck,
}

const G: f64 = 9.81;
/// The paper's end effector [kg].
const EFFECTOR_KG: f64 = 0.115;

/// Runs the whole reproduction; writes every file but README.md/results.json.
pub fn compute(args: &ReproduceArgs) -> Result<Results, CliError> {
    if args.seeds == 0 || args.seeds > 1000 {
        return Err(UsageError::value(
            "--seeds",
            args.seeds,
            "must be in 1..=1000",
        ));
    }
    if args.samples < 10 {
        return Err(UsageError::value("--samples", args.samples, "must be ≥ 10"));
    }
    if !(args.catenary_step.is_finite() && args.catenary_step >= 0.001 && args.catenary_step <= 0.2)
    {
        return Err(UsageError::value(
            "--catenary-step",
            args.catenary_step,
            "must be in [0.001, 0.2] m",
        ));
    }
    if args.grid == 0 || args.grid > 100 {
        return Err(UsageError::value("--grid", args.grid, "must be in 1..=100"));
    }
    std::fs::create_dir_all(&args.out).map_err(|source| LogError::WriteFile {
        path: args.out.clone(),
        source,
    })?;
    let mut rargs = RegionsArgs::paper(args.out.clone());
    rargs.nx = args.grid;
    rargs.ny = args.grid;
    let regions = regions::compute(&rargs)?;
    let experiment = experiment(args)?;
    let catenary = catenary_check(args.catenary_step)?;
    Ok(Results {
        regions,
        experiment,
        catenary,
    })
}

fn tmp_err(e: std::io::Error) -> CliError {
    CliError::Log(LogError::WriteFile {
        path: std::env::temp_dir(),
        source: e,
    })
}

/// One simulated run: (report, path of the fused log). Logs go into `dir`.
fn run_once(
    args: &ReproduceArgs,
    dir: &Path,
    seed: u64,
) -> Result<(FuseReport, PathBuf), CliError> {
    let robot_path = dir.join("robot.toml");
    if !robot_path.exists() {
        std::fs::write(&robot_path, robot::PAPER_PLANAR_TOML).map_err(|source| {
            LogError::WriteFile {
                path: robot_path.clone(),
                source,
            }
        })?;
    }
    let robot = robot::load(&robot_path)?;
    let sim = dir.join(format!("sim{seed}.mcap"));
    let fused = dir.join(format!("fused{seed}.mcap"));
    let sargs = SimulateArgs {
        seed,
        samples: args.samples,
        period: args.period,
        ..SimulateArgs::new(robot_path.clone(), sim.clone())
    };
    simulate::simulate(&sargs, &robot)?;
    let fargs = FuseArgs {
        quiet: true,
        ..FuseArgs::new(sim, robot_path, fused.clone())
    };
    let report = fuse::fuse(&fargs, &robot)?;
    fuse::finish_status(&report)?;
    Ok((report, fused))
}

fn rows_of(report: &FuseReport) -> Vec<Row> {
    report
        .estimators
        .iter()
        .filter_map(|e| {
            let err = e.errors.as_ref()?;
            let method = e.estimator.method()?;
            Some(Row {
                estimator: label(method),
                raw_rms_cm: err.raw.rms_cm,
                raw_max_cm: err.raw.max_cm,
                aligned_rms_cm: err.aligned.rms_cm,
                aligned_max_cm: err.aligned.max_cm,
                paper_cm: method.paper(),
            })
        })
        .collect()
}

fn label(e: Estimator) -> &'static str {
    match e {
        Estimator::Lengths => "lengths only",
        Estimator::Angles => "angles only",
        Estimator::Fusion => "fusion",
    }
}

fn experiment(args: &ReproduceArgs) -> Result<Experiment, CliError> {
    let dir = tempfile::tempdir().map_err(tmp_err)?;
    let (report, fused) = run_once(args, dir.path(), args.seed)?;
    let table = rows_of(&report);
    if table.len() != 3 {
        return Err(CliError::Log(LogError::Data(
            "the simulated experiment has no ground-truth errors".into(),
        )));
    }
    let svg = crate::figures::trajectory_svg(
        &fused,
        "Figs. 7-8 reproduced: pose of the end-effector, ground truth and the three estimators",
    )?;
    crate::png::write_figure(&args.out.join("fig7_8_trajectory.svg"), &svg)?;
    let mut sums = vec![[0.0f64; 4]; 3];
    let (mut beats_raw, mut beats_aligned) = (0, 0);
    for k in 0..args.seeds {
        let seed = args.seed + k;
        let rows = if k == 0 {
            table.clone()
        } else {
            let r = run_once(args, dir.path(), seed)?;
            // Keep the temp folder small.
            let _ = std::fs::remove_file(dir.path().join(format!("sim{seed}.mcap")));
            let _ = std::fs::remove_file(r.1);
            rows_of(&r.0)
        };
        if rows.len() != 3 {
            return Err(CliError::Log(LogError::Data(format!(
                "seed {seed}: the simulated experiment has no ground-truth errors"
            ))));
        }
        for (s, r) in sums.iter_mut().zip(&rows) {
            s[0] += r.raw_rms_cm;
            s[1] += r.raw_max_cm;
            s[2] += r.aligned_rms_cm;
            s[3] += r.aligned_max_cm;
        }
        beats_raw += u64::from(rows[2].raw_rms_cm <= rows[0].raw_rms_cm);
        beats_aligned += u64::from(rows[2].aligned_rms_cm <= rows[0].aligned_rms_cm);
    }
    let n = args.seeds as f64;
    let mean_over_seeds = table
        .iter()
        .zip(&sums)
        .map(|(r, s)| Row {
            raw_rms_cm: s[0] / n,
            raw_max_cm: s[1] / n,
            aligned_rms_cm: s[2] / n,
            aligned_max_cm: s[3] / n,
            ..*r
        })
        .collect();
    Ok(Experiment {
        seed: args.seed,
        samples: args.samples,
        period_s: args.period,
        error_model: ErrorModel::default(),
        matched: report.ground_truth_matched,
        table,
        seeds: args.seeds,
        mean_over_seeds,
        fusion_beats_lengths_raw: beats_raw,
        fusion_beats_lengths_aligned: beats_aligned,
    })
}

/// The paper's anchors \[m\].
const PAPER_ANCHORS: [[f64; 2]; 2] = [[0.0, 0.0], [1.0, 0.0]];

/// Straight-cable tensions of the paper's two cables holding `mass` at `p`; `None` if a
/// cable would have to push.
fn two_cable_tensions(p: [f64; 2], mass: f64) -> Option<(f64, f64)> {
    statics::two_cable_tensions(PAPER_ANCHORS, p, mass * G)
}

fn cat_err(e: catenary::CatenaryError) -> CliError {
    CliError::Log(LogError::Data(format!("catenary: {e}")))
}

/// The paper's cable: 1.5 g/m, stiffness 50 N/mm on a 1 m cable (EA = 50 kN).
fn paper_cable() -> Result<CableProperties, CliError> {
    CableProperties::from_spring_stiffness(0.0015, 50e3, 1.0, G).map_err(cat_err)
}

/// Worst |angle error| over the workspace x ∈ [0.05, 0.95], y ∈ [−0.95, −0.05] among poses
/// whose two straight-cable tensions are ≥ `t_min`.
pub fn paper_scan(t_min: f64, step: f64) -> Result<CatenaryRow, CliError> {
    let scan = PlanarScan {
        origin: [0.05, -0.95],
        extent: 0.9,
        step,
    };
    let worst =
        scan::worst_angle_error(PAPER_ANCHORS, paper_cable()?, EFFECTOR_KG * G, scan, t_min)
            .map_err(cat_err)?;
    Ok(CatenaryRow {
        case: format!("worst over the workspace, both tensions ≥ {t_min} N"),
        tension_n: t_min,
        angle_error_deg: worst.map_or(0.0, |w| w.errors.angle.abs().to_degrees()),
        length_error_mm: worst.map_or(0.0, |w| w.errors.length * 1e3),
        elongation_mm: worst.map_or(0.0, |w| w.errors.elongation * 1e3),
        sag_mm: None,
        pose: worst.map(|w| w.pose),
    })
}

fn catenary_check(step: f64) -> Result<CatenaryCheck, CliError> {
    let props = paper_cable()?;
    let mut paper_rows = Vec::new();
    // The paper's worst case: near anchor 1, the far cable nearly horizontal, ≈ 2 N.
    let p = [0.1, -0.05];
    if let Some((_, t2)) = two_cable_tensions(p, EFFECTOR_KG) {
        let span = Span::planar([1.0, 0.0], p).map_err(cat_err)?;
        let s = catenary::solve_with_tension(span, props, t2).map_err(cat_err)?;
        paper_rows.push(CatenaryRow {
            case: "near anchor 1, far cable (pose 0.1, −0.05)".into(),
            tension_n: t2,
            angle_error_deg: s.angle_error().abs().to_degrees(),
            length_error_mm: s.length_error_unstretched() * 1e3,
            elongation_mm: s.elongation() * 1e3,
            sag_mm: Some(s.sag * 1e3),
            pose: Some(p),
        });
    }
    for t_min in [1.0, 1.5, 2.0, 3.0] {
        paper_rows.push(paper_scan(t_min, step)?);
    }
    let span = Span::planar([0.0, 0.0], [0.95, -0.95]).map_err(cat_err)?;
    let s = catenary::solve_with_tension(span, props, 10.0).map_err(cat_err)?;
    let stretch_10n_mm = s.elongation() * 1e3;
    paper_rows.push(CatenaryRow {
        case: format!(
            "maximal tension over the longest cable ({:.2} m)",
            s.chord_length
        ),
        tension_n: 10.0,
        angle_error_deg: s.angle_error().abs().to_degrees(),
        length_error_mm: s.length_error_unstretched() * 1e3,
        elongation_mm: stretch_10n_mm,
        sag_mm: Some(s.sag * 1e3),
        pose: Some([0.95, -0.95]),
    });
    let big = CableProperties::new(0.064, 1.0e6, G).map_err(cat_err)?;
    let span = Span::new(
        Vector3::new(-7.5, -5.5, 5.5),
        Vector3::new(3.0, 2.0, 0.5),
        Vector3::z(),
    )
    .map_err(cat_err)?;
    let mut cogiro_rows = Vec::new();
    for t in [100.0, 300.0, 1000.0, 3000.0] {
        let s = catenary::solve_with_tension(span, big, t).map_err(cat_err)?;
        cogiro_rows.push(CatenaryRow {
            case: format!("top corner to low centre ({:.2} m)", s.chord_length),
            tension_n: t,
            angle_error_deg: s.angle_error().abs().to_degrees(),
            length_error_mm: s.length_error_unstretched() * 1e3,
            elongation_mm: s.elongation() * 1e3,
            sag_mm: Some(s.sag * 1e3),
            pose: None,
        });
    }
    Ok(CatenaryCheck {
        paper_cable: "1.5 g/m, spring stiffness 50 N/mm on 1 m (EA = 50 kN), 115 g end \
                      effector, tension ≤ 10 N"
            .into(),
        paper_rows,
        stretch_10n_mm,
        cogiro_cable: "0.064 kg/m, EA = 1 MN assumed (steel rope of the 4 mm class), anchor \
                       (−7.5, −5.5, 5.5) m to platform (3, 2, 0.5) m"
            .into(),
        cogiro_rows,
    })
}

fn write(dir: &Path, name: &str, text: &str) -> Result<PathBuf, CliError> {
    let p = dir.join(name);
    cdpm_log::outputs::write_atomic(&p, text.as_bytes())?;
    Ok(p)
}

fn f2(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "–".into()
    }
}

fn md_experiment(rows: &[Row], paper: bool) -> String {
    let mut s = String::from("| estimator | raw rms | raw max | aligned rms | aligned max |");
    if paper {
        s.push_str(" paper I rms | paper I max | paper II rms | paper II max |");
    }
    s.push('\n');
    s.push_str(if paper {
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    } else {
        "|---|---:|---:|---:|---:|\n"
    });
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} |",
            r.estimator,
            f2(r.raw_rms_cm),
            f2(r.raw_max_cm),
            f2(r.aligned_rms_cm),
            f2(r.aligned_max_cm)
        ));
        if paper {
            for v in r.paper_cm {
                s.push_str(&format!(" {} |", f2(v)));
            }
        }
        s.push('\n');
    }
    s
}

fn md_catenary(rows: &[CatenaryRow]) -> String {
    let mut s = String::from(
        "| case | tension [N] | angle error [°] | L0 − chord [mm] | elongation [mm] | sag [mm] | pose [m] |\n\
         |---|---:|---:|---:|---:|---:|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {:.2} | {:.3} | {:.3} | {:.3} | {} | {} |\n",
            r.case,
            r.tension_n,
            r.angle_error_deg,
            r.length_error_mm,
            r.elongation_mm,
            r.sag_mm
                .map(|v| format!("{v:.2}"))
                .unwrap_or_else(|| "–".into()),
            r.pose
                .map(|p| format!("({:.2}, {:.2})", p[0], p[1]))
                .unwrap_or_else(|| "–".into())
        ));
    }
    s
}

/// README.md of the output folder.
pub fn readme(r: &Results, args: &ReproduceArgs) -> String {
    let mut s = readme_intro(args);
    readme_regions(&mut s, &r.regions);
    readme_experiment(&mut s, &r.experiment);
    readme_catenary(&mut s, &r.catenary);
    s.push_str(
        "\n## Files\n\n\
         - [fig5_regions.svg](fig5_regions.svg), [fig6_closeup.svg](fig6_closeup.svg), \
         [regions.json](regions.json): Figs. 5–6 (PNG copies beside the SVGs)\n\
         - [fig7_8_trajectory.svg](fig7_8_trajectory.svg): Figs. 7–8 (and .png)\n\
         - [results.json](results.json): every number above\n",
    );
    s
}

/// The title, the command that regenerates the folder, and what is simulated.
fn readme_intro(args: &ReproduceArgs) -> String {
    let mut s = String::from(
        "# Reproducing the paper\n\n\
         Fortin-Côté, Cardou, Campeau-Lecours, *Improving cable driven parallel robot accuracy \
         through angular position sensors*, IROS 2016. Everything in this folder is generated by\n\n\
         ```sh\ncargo run --release -p cdpm-cli -- reproduce",
    );
    let d = ReproduceArgs::defaults(args.out.clone());
    if args.out != Path::new("docs/reproduce") {
        s.push_str(&format!(" --out {}", args.out.display()));
    }
    for (flag, v, dv) in [
        ("--seed", args.seed, d.seed),
        ("--seeds", args.seeds, d.seeds),
        ("--samples", args.samples, d.samples),
        ("--grid", args.grid as u64, d.grid as u64),
    ] {
        if v != dv {
            s.push_str(&format!(" {flag} {v}"));
        }
    }
    s.push_str(
        "\n```\n\n\
         **Simulated vs the paper.** Figs. 5–6 and the cable-model check are computations in \
         the paper too, and are reproduced as such. The experiment of Sec. VI (Tables I–II, \
         Figs. 7–8) ran on a real two-cable planar rig tracked by a VICON system; here it is a \
         *simulation* of the same architecture (anchors 1 m apart) with the paper's error \
         sources, so its numbers are comparable in size, not equal.\n\n",
    );
    s
}

/// Figs. 5–6: the error regions, the fusion gain and the per-pose table.
fn readme_regions(s: &mut String, g: &RegionsReport) {
    s.push_str(&format!(
        "## Figs. 5 and 6: error regions (eq. 21)\n\n\
         Bounds ±{} m on lengths, ±{}° on angles; {} poses on a grid over x ∈ [0.1, 0.9] m, \
         y ∈ [−0.9, −0.1] m. Regions are drawn around their true pose, magnified ×{} (Fig. 5) \
         and true size in mm (Fig. 6). The fused region is the intersection of the other two.\n\n\
         ![Fig. 5](fig5_regions.png)\n\n![Fig. 6](fig6_closeup.png)\n\n",
        g.length_bound_m,
        g.angle_bound_deg,
        g.grid.len(),
        g.figure_scale.map(|v| v.to_string()).unwrap_or_default()
    ));
    if let Some(gs) = &g.gain {
        s.push_str(&format!(
            "Fusion gain (fused area / smaller single-sensor area) over the {} poses: median \
             **{:.3}**, min {:.3}, max {:.3} (1 = no gain). ",
            gs.poses, gs.median, gs.min, gs.max
        ));
    }
    if let Some(cl) = &g.closeup {
        let a = |v: Option<f64>| v.map(|v| format!("{:.1}", v * 1e6)).unwrap_or("–".into());
        s.push_str(&format!(
            "At the close-up pose ({}, {}): lengths only {} mm², angles only {} mm², fusion {} mm².",
            cl.pose[0],
            cl.pose[1],
            a(cl.lengths.measure),
            a(cl.angles.measure),
            a(cl.fusion.measure)
        ));
    }
    s.push_str("\n\nPer-pose box half-widths [mm] and areas [mm²] (also in `regions.json`):\n\n");
    s.push_str(
        "| x | y | L ±x | L ±y | A ±x | A ±y | F ±x | F ±y | L area | A area | F area | gain |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for p in &g.grid {
        let mut row = format!("| {:.2} | {:.2} |", p.pose[0], p.pose[1]);
        for reg in [&p.lengths, &p.angles, &p.fusion] {
            match reg.half_widths() {
                Some(h) => {
                    for v in h {
                        row.push_str(&format!(" {:.1} |", v * 1e3));
                    }
                }
                None => row.push_str(&format!(" {} | {} |", reg.status, reg.status)),
            }
        }
        for reg in [&p.lengths, &p.angles, &p.fusion] {
            row.push_str(&format!(
                " {} |",
                reg.measure
                    .map(|v| format!("{:.1}", v * 1e6))
                    .unwrap_or_else(|| reg.status.clone())
            ));
        }
        row.push_str(&format!(
            " {} |\n",
            p.fusion_gain
                .map(|v| format!("{v:.3}"))
                .unwrap_or("–".into())
        ));
        s.push_str(&row);
    }
}

/// Tables I–II and Figs. 7–8: the simulated experiment.
fn readme_experiment(s: &mut String, e: &Experiment) {
    let em = &e.error_model;
    s.push_str(&format!(
        "\n## Tables I and II, Figs. 7 and 8: the experiment (simulated)\n\n\
         The paper's planar robot (`builtin:paper_planar`) follows a slow Lissajous figure \
         (period {} s, {} samples at 100 Hz: quasi-static). Simulated error sources, after the \
         paper's Sec. VI: cable lengths with a constant offset per cable (σ = {} cm, encoder \
         initialisation), backlash {} mm, noise σ = {} mm, resolution {} mm; angles with a \
         constant offset per sensor (σ = {:.1}°, initialisation), noise σ = {:.2}°, 12-bit \
         resolution; joint dropouts {} %, message dropouts {} %; ground truth (vision) noise \
         σ = {} mm. Estimators: lengths only (two-circle intersection), angles only \
         (two-line intersection), fusion (eqs. 19–20), all started from the previous pose. \
         Raw = Table I; aligned = Table II (the initial offset between each estimate and the \
         ground truth removed).\n\n\
         Position error vs ground truth [cm], seed {} ({} samples matched):\n\n",
        e.period_s,
        e.samples,
        em.length_offset * 100.0,
        em.backlash * 1e3,
        em.length_noise * 1e3,
        em.length_resolution * 1e3,
        em.angle_offset.to_degrees(),
        em.angle_noise.to_degrees(),
        em.joint_dropout * 100.0,
        em.message_dropout * 100.0,
        em.truth_noise * 1e3,
        e.seed,
        e.matched
    ));
    s.push_str(&md_experiment(&e.table, true));
    s.push_str(&format!(
        "\nMean over {} seeds ({}–{}); the fusion's rms is ≤ the lengths-only rms in {}/{} \
         seeds raw and {}/{} aligned:\n\n",
        e.seeds,
        e.seed,
        e.seed + e.seeds - 1,
        e.fusion_beats_lengths_raw,
        e.seeds,
        e.fusion_beats_lengths_aligned,
        e.seeds
    ));
    s.push_str(&md_experiment(&e.mean_over_seeds, false));
    s.push_str(
        "\nThe raw numbers are dominated by the random initialisation offsets (one draw per \
         seed), so they vary from seed to seed; that is why the spread over seeds is shown.\n\n\
         ![Figs. 7 and 8](fig7_8_trajectory.png)\n\n",
    );
}

/// The cable-model check.
fn readme_catenary(s: &mut String, c: &CatenaryCheck) {
    s.push_str(&format!(
        "## Cable model check (Sec. VI): elastic catenary vs straight cable\n\n\
         Irvine's elastic catenary against the straight, massless, inextensible cable of the \
         estimators. The paper's cable: {}. Tensions from the straight-cable statics of the \
         end effector's weight. **The angle error grows as the tension falls** (≈ w·ℓ/(2T)), \
         so the worst case depends on the minimum tension allowed: the paper's ≈ 0.21° \
         corresponds to a minimum tension of ≈ 1.8–2 N (the far cable, end effector near an anchor). Stretch at 10 N over the longest cable: \
         **{:.3} mm** (paper: < 0.5 mm).\n\n",
        c.paper_cable, c.stretch_10n_mm
    ));
    s.push_str(&md_catenary(&c.paper_rows));
    s.push_str(&format!(
        "\nA CoGiRo-size cable for contrast ({}): at realistic tensions the straight-cable \
         model is off by tenths of a degree and millimetres.\n\n",
        c.cogiro_cable
    ));
    s.push_str(&md_catenary(&c.cogiro_rows));
}

/// The text printed on stdout.
fn summary(r: &Results) -> String {
    let mut s = String::new();
    s.push_str(&regions::summary_text(&r.regions));
    s.push_str(&format!(
        "\nexperiment (simulated), seed {}: position error [cm]\n{}",
        r.experiment.seed,
        md_experiment(&r.experiment.table, true)
    ));
    s.push_str(&format!(
        "mean over {} seeds:\n{}",
        r.experiment.seeds,
        md_experiment(&r.experiment.mean_over_seeds, false)
    ));
    s.push_str("\ncable model check (paper's cable):\n");
    s.push_str(&md_catenary(&r.catenary.paper_rows));
    s.push_str("CoGiRo-size cable:\n");
    s.push_str(&md_catenary(&r.catenary.cogiro_rows));
    s
}

/// Runs `cdpm reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    cdpm_log::outputs::check_output_folder(&args.out, &[], &[])?;
    let r = compute(args)?;
    write(&args.out, "README.md", &readme(&r, args))?;
    let mut json = serde_json::to_string_pretty(&r).unwrap_or_default();
    json.push('\n');
    write(&args.out, "results.json", &json)?;
    let mut text = summary(&r);
    text.push_str(&format!(
        "\nwrote {}/README.md, results.json and the figures\n",
        args.out.display()
    ));
    print_stdout(&text)
}
