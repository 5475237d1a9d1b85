//! `cdpm regions`: the linearised error regions of eqs. (21)–(23) over a grid of poses —
//! lengths only, angles only and their intersection (fusion) — as SVG figures like the
//! paper's Figs. 5 and 6, with per-pose box sizes and areas and the fusion gain on stdout.

use std::path::{Path, PathBuf};

use cdpm_analysis::DynRobot;
use cdpm_analysis::regions::{self, ErrorBounds, GainSummary, MapOptions, RegionSummary};
use cdpm_analysis::workspace::{self, AnchorBox};
use cdpm_core::PoseModel;
use clap::Args;
use serde::Serialize;

use crate::error::{CliError, LogError, UsageError, print_stdout};
use crate::svg::trim;
use cdpm_log::robot;

/// Help text after the options.
pub const AFTER_HELP: &str = "\
For a planar point robot (the paper's, the default) writes DIR/fig5_regions.svg (the three \
regions at every grid pose, drawn around the true pose and scaled up by the factor stated on \
the figure) and DIR/fig6_closeup.svg (the regions at --closeup, true size in mm), and \
DIR/regions.json. Other pose models get the bounding boxes (LPs) as a table and the JSON only.

The grid lies in the plane of the anchors' first two coordinates, below the anchors \
(planar: y < anchors; spatial: at the workspace centre's height, no rotation).

Exit codes:
  0  success
  1  a file could not be written
  2  usage error (bad arguments or robot file)";

/// Arguments of `cdpm regions`.
#[derive(Debug, Clone, Args)]
pub struct RegionsArgs {
    #[arg(long, value_name = "FILE", default_value = "builtin:paper_planar", help = robot::ROBOT_HELP)]
    pub robot: PathBuf,
    /// Error bound on every cable length, ± (m).
    #[arg(long, value_name = "M", default_value_t = 0.02)]
    pub length_bound: f64,
    /// Error bound on every cable angle, ± (degrees).
    #[arg(long, value_name = "DEG", default_value_t = 1.8)]
    pub angle_bound: f64,
    /// Grid range of the first coordinate (default: the anchors' span, 10 % margins).
    #[arg(long, num_args = 2, value_names = ["X0", "X1"], allow_negative_numbers = true)]
    pub x: Option<Vec<f64>>,
    /// Grid range of the second coordinate (default: planar, 10 %–90 % of the anchors' span
    /// below them; spatial, the anchors' span with 10 % margins).
    #[arg(long, num_args = 2, value_names = ["Y0", "Y1"], allow_negative_numbers = true)]
    pub y: Option<Vec<f64>>,
    /// Grid points along the first coordinate.
    #[arg(long, default_value_t = 5)]
    pub nx: usize,
    /// Grid points along the second coordinate.
    #[arg(long, default_value_t = 5)]
    pub ny: usize,
    /// Magnification of the regions in the Fig.-5 figure (default: chosen so that regions
    /// fit their grid cell; a round number, stated on the figure).
    #[arg(long)]
    pub scale: Option<f64>,
    /// Pose of the Fig.-6 close-up (planar).
    #[arg(long, num_args = 2, value_names = ["X", "Y"], allow_negative_numbers = true, default_values_t = [0.5, -0.3])]
    pub closeup: Vec<f64>,
    /// Folder for the figures and regions.json (created if needed).
    #[arg(long, value_name = "DIR", default_value = "cdpm-regions")]
    pub out: PathBuf,
}

impl RegionsArgs {
    /// The defaults (the paper's Figs. 5–6) writing into `out`.
    pub fn paper(out: PathBuf) -> Self {
        RegionsArgs {
            robot: PathBuf::from("builtin:paper_planar"),
            length_bound: 0.02,
            angle_bound: 1.8,
            x: None,
            y: None,
            nx: 5,
            ny: 5,
            scale: None,
            closeup: vec![0.5, -0.3],
            out,
        }
    }
}

/// One region at one pose.
#[derive(Debug, Clone, Serialize)]
pub struct Region {
    /// `bounded`, `unbounded`, `empty` or `undefined`.
    pub status: String,
    /// `[lo, hi]` of the pose error per coordinate (m, rad), when bounded.
    pub bbox: Option<Vec<[f64; 2]>>,
    /// Vertices (counter-clockwise) of the exact polygon, 2-DOF robots only.
    pub polygon: Option<Vec<[f64; 2]>>,
    /// Polygon area (m²) for 2 DOF, box volume otherwise.
    pub measure: Option<f64>,
    /// Why the region is not bounded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl Region {
    fn of(r: &RegionSummary) -> Self {
        match r {
            RegionSummary::Bounded {
                bbox,
                measure,
                polygon,
                ..
            } => Region {
                status: r.status().into(),
                bbox: Some(bbox.clone()),
                polygon: polygon.clone(),
                measure: Some(*measure),
                reason: None,
            },
            _ => Region {
                status: r.status().into(),
                bbox: None,
                polygon: None,
                measure: None,
                reason: r.reason().map(str::to_string),
            },
        }
    }
    /// Half-widths of the box, when bounded.
    pub fn half_widths(&self) -> Option<Vec<f64>> {
        self.bbox.as_ref().map(|b| regions::box_half_widths(b))
    }
}

/// The three regions at one pose.
#[derive(Debug, Clone, Serialize)]
pub struct PoseRegions {
    pub pose: Vec<f64>,
    pub lengths: Region,
    pub angles: Region,
    pub fusion: Region,
    /// Fused measure / smaller bounded single-sensor measure.
    pub fusion_gain: Option<f64>,
}

/// Everything `cdpm regions` computes (also `regions.json`).
#[derive(Debug, Clone, Serialize)]
pub struct RegionsReport {
    pub robot: String,
    pub model: String,
    pub length_bound_m: f64,
    pub angle_bound_deg: f64,
    pub coordinates: Vec<&'static str>,
    pub grid: Vec<PoseRegions>,
    pub gain: Option<GainSummary>,
    pub closeup: Option<PoseRegions>,
    /// Magnification used in the Fig.-5 figure.
    pub figure_scale: Option<f64>,
    /// Files written.
    pub files: Vec<String>,
}

fn coordinate_names(model: PoseModel) -> Vec<&'static str> {
    match model {
        PoseModel::PlanarPoint => vec!["x", "y"],
        PoseModel::PlanarRigid => vec!["x", "y", "yaw"],
        PoseModel::SpatialPoint => vec!["x", "y", "z"],
        PoseModel::SpatialRigid => vec!["x", "y", "z", "rx", "ry", "rz"],
    }
}

/// The three regions at every pose of `poses` with bounds `±length` \[m\], `±angle` \[rad\]
/// ([`cdpm_analysis::regions::workspace_map`]; the fused region is the intersection of the
/// two single-sensor regions, eq. 21).
pub fn regions_at(
    robot: &DynRobot,
    poses: &[Vec<f64>],
    length: f64,
    angle: f64,
) -> Result<Vec<PoseRegions>, CliError> {
    let flat: Vec<f64> = poses.concat();
    let map = robot
        .workspace_map(
            &flat,
            &ErrorBounds::symmetric(length, angle),
            &MapOptions::default(),
        )
        .map_err(|e| LogError::Usage(e.into()))?;
    Ok(map
        .iter()
        .zip(poses)
        .map(|(e, p)| PoseRegions {
            pose: p.clone(),
            lengths: Region::of(&e.lengths),
            angles: Region::of(&e.angles),
            fusion: Region::of(&e.fusion),
            fusion_gain: e.fusion_gain,
        })
        .collect())
}

fn range(v: &Option<Vec<f64>>, default: [f64; 2], name: &str) -> Result<[f64; 2], CliError> {
    match v.as_deref() {
        None => Ok(default),
        Some([a, b]) if a.is_finite() && b.is_finite() => Ok([*a, *b]),
        Some(v) => Err(UsageError::value(
            format!("--{name}"),
            format!("{v:?}"),
            "needs two finite numbers",
        )),
    }
}

/// The grid poses (full pose vectors) of `args` for `robot`.
pub fn grid_poses(args: &RegionsArgs, robot: &DynRobot) -> Result<Vec<Vec<f64>>, CliError> {
    if args.nx == 0 || args.ny == 0 || args.nx.saturating_mul(args.ny) > 10_000 {
        return Err(UsageError::value(
            "--nx × --ny",
            format!("{} × {}", args.nx, args.ny),
            "each ≥ 1, with at most 10000 grid poses",
        ));
    }
    let (dx, dy) = workspace::default_grid_ranges(robot);
    let xr = range(&args.x, dx, "x")?;
    let yr = range(&args.y, dy, "y")?;
    Ok(workspace::grid_poses(robot, xr, yr, args.nx, args.ny))
}

/// Computes the report and writes the figures and regions.json into `args.out`.
pub fn compute(args: &RegionsArgs) -> Result<RegionsReport, CliError> {
    if !(args.length_bound.is_finite() && args.length_bound > 0.0) {
        return Err(UsageError::value(
            "--length-bound",
            args.length_bound,
            "must be > 0",
        ));
    }
    if !(args.angle_bound.is_finite() && args.angle_bound > 0.0 && args.angle_bound < 90.0) {
        return Err(UsageError::value(
            "--angle-bound",
            args.angle_bound,
            "must be in (0, 90) degrees",
        ));
    }
    if let Some(s) = args.scale
        && !(s.is_finite() && s > 0.0)
    {
        return Err(UsageError::value("--scale", s, "must be > 0"));
    }
    if !args.closeup.iter().all(|v| v.is_finite()) || args.closeup.len() != 2 {
        return Err(UsageError::value(
            "--closeup",
            format!("{:?}", args.closeup),
            "needs two finite numbers",
        ));
    }
    let robot = robot::load(&args.robot)?;
    let model = robot.model();
    let (lb, ab) = (args.length_bound, args.angle_bound.to_radians());
    let poses = grid_poses(args, &robot)?;
    let grid = regions_at(&robot, &poses, lb, ab)?;
    let gain = regions::gain_summary(grid.iter().map(|p| p.fusion_gain));
    std::fs::create_dir_all(&args.out).map_err(|source| LogError::WriteFile {
        path: args.out.clone(),
        source,
    })?;
    let mut files = Vec::new();
    let mut closeup = None;
    let mut figure_scale = None;
    if model == PoseModel::PlanarPoint {
        let scale = args.scale.unwrap_or_else(|| auto_scale(args, &grid));
        figure_scale = Some(scale);
        let svg = fig5_svg(&robot, args, &grid, scale);
        files.extend(figure(&args.out, "fig5_regions.svg", &svg)?);
        let c = regions_at(&robot, std::slice::from_ref(&args.closeup), lb, ab)?.remove(0);
        let svg = fig6_svg(args, &c);
        files.extend(figure(&args.out, "fig6_closeup.svg", &svg)?);
        closeup = Some(c);
    }
    let mut report = RegionsReport {
        robot: args.robot.display().to_string(),
        model: format!("{model:?}"),
        length_bound_m: lb,
        angle_bound_deg: args.angle_bound,
        coordinates: coordinate_names(model),
        grid,
        gain,
        closeup,
        figure_scale,
        files,
    };
    report
        .files
        .push(args.out.join("regions.json").display().to_string());
    let mut json = serde_json::to_string_pretty(&report).unwrap_or_default();
    json.push('\n');
    write(&args.out, "regions.json", &json)?;
    Ok(report)
}

fn write(dir: &Path, name: &str, text: &str) -> Result<String, CliError> {
    let p = dir.join(name);
    cdpm_log::outputs::write_atomic(&p, text.as_bytes())?;
    Ok(p.display().to_string())
}

/// A figure as SVG and PNG; the paths written.
fn figure(dir: &Path, name: &str, svg: &str) -> Result<Vec<String>, CliError> {
    let files = crate::png::write_figure(&dir.join(name), svg)?;
    Ok(files.iter().map(|p| p.display().to_string()).collect())
}

fn fmt_opt(v: Option<f64>, mul: f64, prec: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{:.*}", prec, v * mul),
        _ => "-".into(),
    }
}

/// The per-pose table: half-widths of the boxes \[mm / mrad\] and areas \[mm²\] (2 DOF) or box
/// volumes (otherwise), and the gain.
pub fn table(report: &RegionsReport) -> String {
    let names = &report.coordinates;
    let two = names.len() == 2;
    let mut header: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    for (tag, _) in [("L", 0), ("A", 1), ("F", 2)] {
        for n in names {
            let unit = if matches!(*n, "yaw" | "rx" | "ry" | "rz") {
                "mrad"
            } else {
                "mm"
            };
            header.push(format!("{tag} ±{n} [{unit}]"));
        }
    }
    if two {
        header.extend(["L area".into(), "A area".into(), "F area [mm²]".into()]);
    } else {
        header.extend(["L vol".into(), "A vol".into(), "F vol".into()]);
    }
    header.push("gain F/min".into());
    let mut rows = Vec::new();
    for p in &report.grid {
        let mut row: Vec<String> = p.pose[..2].iter().map(|v| format!("{v:.3}")).collect();
        row.extend(p.pose[2..].iter().map(|v| format!("{v:.3}")));
        row.truncate(names.len());
        for r in [&p.lengths, &p.angles, &p.fusion] {
            match r.half_widths() {
                Some(h) => row.extend(h.iter().map(|v| format!("{:.2}", v * 1e3))),
                None => row.extend(std::iter::repeat_n(r.status.clone(), names.len())),
            }
        }
        let mul = if two { 1e6 } else { 1.0 };
        for r in [&p.lengths, &p.angles, &p.fusion] {
            row.push(if two {
                fmt_opt(r.measure, mul, 1)
            } else {
                r.measure
                    .map(|v| format!("{v:.2e}"))
                    .unwrap_or_else(|| r.status.clone())
            });
        }
        row.push(fmt_opt(p.fusion_gain, 1.0, 3));
        rows.push(row);
    }
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    cdpm_log::format::table("  ", &h, &rows)
}

/// The text `cdpm regions` prints.
pub fn summary_text(report: &RegionsReport) -> String {
    let mut s = format!(
        "error regions of eq. (21) for {} ({}), bounds ±{} m on lengths, ±{}° on angles, {} \
         grid poses\n  L = lengths only, A = angles only, F = fusion (intersection); ± = box \
         half-widths\n",
        report.robot,
        report.model,
        report.length_bound_m,
        report.angle_bound_deg,
        report.grid.len()
    );
    s.push_str(&table(report));
    match &report.gain {
        Some(g) => s.push_str(&format!(
            "fusion gain (fused / smaller single-sensor measure: area, or box volume beyond 2 DOF) over {} poses: median {:.3}, \
             min {:.3}, max {:.3}\n",
            g.poses, g.median, g.min, g.max
        )),
        None => s.push_str("fusion gain: no pose with a bounded fused region\n"),
    }
    if let Some(c) = &report.closeup {
        s.push_str(&format!(
            "close-up at ({}, {}): areas L {} mm², A {} mm², F {} mm²\n",
            c.pose[0],
            c.pose[1],
            fmt_opt(c.lengths.measure, 1e6, 1),
            fmt_opt(c.angles.measure, 1e6, 1),
            fmt_opt(c.fusion.measure, 1e6, 1),
        ));
    }
    if let Some(sc) = report.figure_scale {
        s.push_str(&format!("figures drawn with regions magnified ×{sc}\n"));
    }
    s.push_str("wrote:\n");
    for f in &report.files {
        s.push_str(&format!("  {f}\n"));
    }
    s
}

/// Runs `cdpm regions`.
pub fn run(args: &RegionsArgs) -> Result<(), CliError> {
    let files = [
        "fig5_regions.svg",
        "fig5_regions.png",
        "fig6_closeup.svg",
        "fig6_closeup.png",
        "regions.json",
    ];
    cdpm_log::outputs::check_output_folder(&args.out, &files, &[("--robot file", &args.robot)])?;
    let report = compute(args)?;
    print_stdout(&summary_text(&report))
}

// ---------------------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------------------

/// Label, stroke colour and fill of each region. The fused region is the intersection of
/// the other two, drawn last with an opaque fill: a translucent one would blend with the
/// blue and green beneath it into a colour unlike its legend.
const COLOURS: [(&str, &str, &str); 3] = [
    (
        "lengths only",
        "#1f77b4",
        "fill=\"#1f77b4\" fill-opacity=\"0.25\"",
    ),
    (
        "angles only",
        "#2ca02c",
        "fill=\"#2ca02c\" fill-opacity=\"0.25\"",
    ),
    ("fusion (intersection)", "#d62728", "fill=\"#f4b4b4\""),
];

fn nice(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .rfind(|s| *s <= v)
        .unwrap_or(mag)
}

/// A round magnification that makes the median single-sensor region fill about 40 % of a
/// grid cell.
fn auto_scale(args: &RegionsArgs, grid: &[PoseRegions]) -> f64 {
    let cell = cell_size(args, grid);
    let mut ext: Vec<f64> = grid
        .iter()
        .flat_map(|p| [&p.lengths, &p.angles])
        .filter_map(|r| r.half_widths())
        .map(|h| h.iter().copied().fold(0.0, f64::max))
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    if ext.is_empty() {
        return 1.0;
    }
    ext.sort_by(f64::total_cmp);
    let med = ext[ext.len() / 2];
    nice(0.4 * cell / med)
}

fn cell_size(args: &RegionsArgs, grid: &[PoseRegions]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in grid {
        for k in 0..2 {
            lo[k] = lo[k].min(p.pose[k]);
            hi[k] = hi[k].max(p.pose[k]);
        }
    }
    let c = [
        (hi[0] - lo[0]) / (args.nx.max(2) - 1) as f64,
        (hi[1] - lo[1]) / (args.ny.max(2) - 1) as f64,
    ];
    let m = c[0].min(c[1]);
    if m.is_finite() && m > 0.0 {
        m
    } else {
        c[0].max(c[1]).max(0.1)
    }
}

fn poly_points(poly: &[[f64; 2]], map: impl Fn(f64, f64) -> (f64, f64)) -> String {
    poly.iter()
        .map(|v| {
            let (x, y) = map(v[0], v[1]);
            format!("{x:.2},{y:.2}")
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn legend(s: &mut String, x: f64, y: f64) {
    for (k, (label, colour, fill)) in COLOURS.iter().enumerate() {
        let ly = y + 18.0 * k as f64;
        s.push_str(&format!(
            "<rect x=\"{x}\" y=\"{}\" width=\"14\" height=\"10\" {fill} \
             stroke=\"{colour}\"/><text x=\"{}\" y=\"{}\">{label}</text>\n",
            ly - 9.0,
            x + 20.0,
            ly
        ));
    }
}

fn draw_regions(s: &mut String, p: &PoseRegions, map: &dyn Fn(f64, f64) -> (f64, f64)) {
    for (r, (_, colour, fill)) in [&p.lengths, &p.angles, &p.fusion].iter().zip(COLOURS) {
        if let Some(poly) = &r.polygon {
            s.push_str(&format!(
                "<polygon points=\"{}\" {fill} stroke=\"{colour}\" stroke-width=\"1.2\"/>\n",
                poly_points(poly, map)
            ));
        }
    }
}

/// The plot area of Fig. 5: the world window `[wx0, wx1] × [wy0, wy1]` \[m\] drawn at `k`
/// pixels per metre into the `px × py` box at (`ml`, `mt`).
#[derive(Debug, Clone, Copy)]
struct Frame {
    wx0: f64,
    wx1: f64,
    wy0: f64,
    wy1: f64,
    ml: f64,
    mt: f64,
    px: f64,
    py: f64,
    k: f64,
}

impl Frame {
    /// The world window `[wx0, wx1, wy0, wy1]` drawn `px` pixels wide at the margins
    /// (`ml`, `mt`), the height to scale.
    fn new([wx0, wx1, wy0, wy1]: [f64; 4], (ml, mt): (f64, f64), px: f64) -> Self {
        let k = px / (wx1 - wx0);
        let py = (wy1 - wy0) * k;
        Frame {
            wx0,
            wx1,
            wy0,
            wy1,
            ml,
            mt,
            px,
            py,
            k,
        }
    }

    fn sx(&self, x: f64) -> f64 {
        self.ml + (x - self.wx0) * self.k
    }
    fn sy(&self, y: f64) -> f64 {
        self.mt + (self.wy1 - y) * self.k
    }
}

/// The grid lines, tick labels and axis names of Fig. 5.
fn fig5_axes(s: &mut String, f: &Frame) {
    let [wx0, wx1, wy0, wy1] = [f.wx0, f.wx1, f.wy0, f.wy1];
    let [ml, mt, px, py] = [f.ml, f.mt, f.px, f.py];
    let (sx, sy) = (|x| f.sx(x), |y| f.sy(y));
    // ticks every 0.1 m (or a nice step)
    let step = nice((wx1 - wx0) / 8.0);
    let mut t = (wx0 / step).ceil() * step;
    while t <= wx1 {
        s.push_str(&format!(
            "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"{mt}\" y2=\"{1:.1}\" stroke=\"#eee\"/>\
             <text x=\"{0:.1}\" y=\"{2:.1}\" text-anchor=\"middle\">{3}</text>\n",
            sx(t),
            mt + py,
            mt + py + 15.0,
            trim(t)
        ));
        t += step;
    }
    let mut t = (wy0 / step).ceil() * step;
    while t <= wy1 {
        s.push_str(&format!(
            "<line x1=\"{ml}\" x2=\"{0:.1}\" y1=\"{1:.1}\" y2=\"{1:.1}\" stroke=\"#eee\"/>\
             <text x=\"{2:.1}\" y=\"{3:.1}\" text-anchor=\"end\">{4}</text>\n",
            ml + px,
            sy(t),
            ml - 5.0,
            sy(t) + 4.0,
            trim(t)
        ));
        t += step;
    }
    s.push_str(&format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">x [m]</text>\n\
         <text transform=\"translate({},{:.1}) rotate(-90)\" text-anchor=\"middle\">y [m]</text>\n",
        ml + px / 2.0,
        mt + py + 35.0,
        ml - 40.0,
        mt + py / 2.0
    ));
}

/// Fig. 5: the workspace with anchors and the three regions (magnified) at every grid pose.
fn fig5_svg(robot: &DynRobot, args: &RegionsArgs, grid: &[PoseRegions], scale: f64) -> String {
    let AnchorBox {
        lo: alo, hi: ahi, ..
    } = AnchorBox::of(robot);
    let cell = cell_size(args, grid);
    let (mut lo, mut hi) = ([alo[0], alo[1]], [ahi[0], ahi[1]]);
    for p in grid {
        for k in 0..2 {
            lo[k] = lo[k].min(p.pose[k]);
            hi[k] = hi[k].max(p.pose[k]);
        }
    }
    let pad = 0.6 * cell;
    let (wx0, wx1, wy0, wy1) = (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad);
    let (ml, mt, mr, mb) = (60.0, 50.0, 200.0, 50.0);
    let frame = Frame::new([wx0, wx1, wy0, wy1], (ml, mt), 700.0);
    let Frame { px, py, k, .. } = frame;
    let (w, h) = (ml + px + mr, mt + py + mb);
    let sx = move |x: f64| frame.sx(x);
    let sy = move |y: f64| frame.sy(y);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" \
         viewBox=\"0 0 {w:.0} {h:.0}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{:.1}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">Error regions \
         (eq. 21): ±{} m on lengths, ±{}° on angles — regions magnified ×{scale}</text>\n\
         <defs><clipPath id=\"plot\"><rect x=\"{ml}\" y=\"{mt}\" width=\"{px:.1}\" \
         height=\"{py:.1}\"/></clipPath></defs>\n\
         <rect x=\"{ml}\" y=\"{mt}\" width=\"{px:.1}\" height=\"{py:.1}\" fill=\"none\" \
         stroke=\"#444\"/>\n",
        (ml + px / 2.0),
        args.length_bound,
        args.angle_bound
    );
    fig5_axes(&mut s, &frame);
    s.push_str("<g clip-path=\"url(#plot)\">\n");
    for g in &robot.geometry().anchors {
        s.push_str(&format!(
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"10\" height=\"10\" fill=\"black\"/>\n",
            sx(g[0]) - 5.0,
            sy(g[1]) - 5.0
        ));
    }
    for p in grid {
        let (x0, y0) = (p.pose[0], p.pose[1]);
        let map = move |dx: f64, dy: f64| (sx(x0 + scale * dx), sy(y0 + scale * dy));
        draw_regions(&mut s, p, &map);
        s.push_str(&format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2\" fill=\"black\"/>\n",
            sx(x0),
            sy(y0)
        ));
        if p.lengths.polygon.is_none() || p.angles.polygon.is_none() {
            s.push_str(&format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">unbounded</text>\n",
                sx(x0) + 4.0,
                sy(y0) - 4.0
            ));
        }
    }
    s.push_str("</g>\n");
    let lx = ml + px + 15.0;
    legend(&mut s, lx, mt + 20.0);
    let (bar_m, bar_px) = scale_bar(scale * k);
    s.push_str(&format!(
        "<text x=\"{lx}\" y=\"{:.1}\">■ anchors, • true poses</text>\n\
         <text x=\"{lx}\" y=\"{:.1}\">regions ×{scale}:</text>\n\
         <line x1=\"{lx}\" x2=\"{:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"black\" stroke-width=\"2\"/>\n\
         <text x=\"{lx}\" y=\"{:.1}\">= {} mm of error</text>\n",
        mt + 85.0,
        mt + 110.0,
        lx + bar_px,
        mt + 122.0,
        mt + 122.0,
        mt + 140.0,
        trim(1e3 * bar_m)
    ));
    s.push_str("</svg>\n");
    s
}

/// A scale bar of a round error length [m] and its length in pixels, 50–100 px whatever
/// the magnification (`px_per_m`: pixels per metre of error, the magnification included).
fn scale_bar(px_per_m: f64) -> (f64, f64) {
    let m = nice(100.0 / px_per_m);
    (m, m * px_per_m)
}

/// Fig. 6: the regions at one pose, true size (mm).
fn fig6_svg(args: &RegionsArgs, p: &PoseRegions) -> String {
    let mut ext = 0.0f64;
    for r in [&p.lengths, &p.angles, &p.fusion] {
        if let Some(b) = &r.bbox {
            for iv in b {
                ext = ext.max(iv[0].abs()).max(iv[1].abs());
            }
        }
    }
    if !(ext.is_finite() && ext > 0.0) {
        ext = 0.01;
    }
    let half = ext * 1.1 * 1e3; // mm
    let (ml, mt, mr, mb) = (60.0, 50.0, 200.0, 50.0);
    let px = 500.0;
    let k = px / (2.0 * half);
    let (w, h) = (ml + px + mr, mt + px + mb);
    let sx = move |x: f64| ml + (x + half) * k;
    let sy = move |y: f64| mt + (half - y) * k;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" \
         viewBox=\"0 0 {w:.0} {h:.0}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{:.1}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">Error regions at \
         x = {} m, y = {} m (true size; ±{} m, ±{}°)</text>\n\
         <rect x=\"{ml}\" y=\"{mt}\" width=\"{px}\" height=\"{px}\" fill=\"none\" stroke=\"#444\"/>\n",
        ml + px / 2.0,
        p.pose[0],
        p.pose[1],
        args.length_bound,
        args.angle_bound
    );
    let step = nice(2.0 * half / 8.0);
    let mut t = (-half / step).ceil() * step;
    while t <= half {
        s.push_str(&format!(
            "<line x1=\"{0:.1}\" x2=\"{0:.1}\" y1=\"{mt}\" y2=\"{1:.1}\" stroke=\"#eee\"/>\
             <text x=\"{0:.1}\" y=\"{2:.1}\" text-anchor=\"middle\">{3}</text>\n\
             <line x1=\"{ml}\" x2=\"{1:.1}\" y1=\"{4:.1}\" y2=\"{4:.1}\" stroke=\"#eee\"/>\
             <text x=\"{5:.1}\" y=\"{6:.1}\" text-anchor=\"end\">{3}</text>\n",
            sx(t),
            mt + px,
            mt + px + 15.0,
            trim(t),
            sy(t),
            ml - 5.0,
            sy(t) + 4.0,
        ));
        t += step;
    }
    s.push_str(&format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">Δx [mm]</text>\n\
         <text transform=\"translate({},{:.1}) rotate(-90)\" text-anchor=\"middle\">Δy [mm]</text>\n",
        ml + px / 2.0,
        mt + px + 35.0,
        ml - 40.0,
        mt + px / 2.0
    ));
    let map = move |dx: f64, dy: f64| (sx(dx * 1e3), sy(dy * 1e3));
    draw_regions(&mut s, p, &map);
    s.push_str(&format!(
        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"black\"/>\n",
        sx(0.0),
        sy(0.0)
    ));
    let lx = ml + px + 15.0;
    legend(&mut s, lx, mt + 20.0);
    for (j, (r, name)) in [(&p.lengths, "L"), (&p.angles, "A"), (&p.fusion, "F")]
        .iter()
        .enumerate()
    {
        s.push_str(&format!(
            "<text x=\"{lx}\" y=\"{:.1}\">{name} area: {} mm²</text>\n",
            mt + 90.0 + 18.0 * j as f64,
            fmt_opt(r.measure, 1e6, 1)
        ));
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_bars_are_visible_and_round() {
        for px_per_m in [3.0, 70.0, 700.0, 7e3, 1.3e4, 7e5] {
            let (m, px) = scale_bar(px_per_m);
            assert!(
                (50.0 - 1e-9..=100.0 + 1e-9).contains(&px),
                "{px_per_m}: {px} px"
            );
            let mantissa = m / 10f64.powf(m.log10().floor());
            assert!(
                [1.0, 2.0, 5.0].iter().any(|r| (mantissa - r).abs() < 1e-9),
                "{m}"
            );
        }
    }

    #[test]
    fn paper_grid_fusion_never_larger() {
        let dir = tempfile::tempdir().unwrap();
        let args = RegionsArgs::paper(dir.path().to_path_buf());
        let r = compute(&args).unwrap();
        assert_eq!(r.grid.len(), 25);
        for p in &r.grid {
            let f = p.fusion.measure.unwrap();
            for s in [p.lengths.measure, p.angles.measure].into_iter().flatten() {
                assert!(f <= s * (1.0 + 1e-9), "{:?}: {f} > {s}", p.pose);
            }
        }
        assert!(r.gain.unwrap().max <= 1.0 + 1e-9);
        let svg = std::fs::read_to_string(dir.path().join("fig5_regions.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("magnified ×"));
        assert_eq!(svg.matches("<polygon").count(), 75);
    }

    #[test]
    fn bad_input_is_usage_error() {
        let dir = tempfile::tempdir().unwrap();
        let mut args = RegionsArgs::paper(dir.path().to_path_buf());
        args.length_bound = -1.0;
        assert!(matches!(
            compute(&args),
            Err(CliError::Log(LogError::Usage(_)))
        ));
        let mut args = RegionsArgs::paper(dir.path().to_path_buf());
        args.nx = 0;
        assert!(matches!(
            compute(&args),
            Err(CliError::Log(LogError::Usage(_)))
        ));
        let mut args = RegionsArgs::paper(dir.path().to_path_buf());
        args.x = Some(vec![f64::NAN, 1.0]);
        assert!(matches!(
            compute(&args),
            Err(CliError::Log(LogError::Usage(_)))
        ));
    }

    #[test]
    fn spatial_robot_gets_boxes() {
        let dir = tempfile::tempdir().unwrap();
        let mut args = RegionsArgs::paper(dir.path().to_path_buf());
        args.robot = PathBuf::from("builtin:cogiro");
        args.nx = 2;
        args.ny = 2;
        let r = compute(&args).unwrap();
        assert!(r.files.iter().all(|f| !f.ends_with(".svg")));
        assert!(r.grid.iter().all(|p| p.fusion.bbox.is_some()));
        assert!(table(&r).contains("F ±rz"));
    }
}
