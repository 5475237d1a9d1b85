//! `cdpm reproduce` at reduced size: the numbers stay within the stated tolerances.

use cdpm_cli::commands::reproduce::{self, ReproduceArgs};

#[test]
fn reproduction_numbers_within_tolerances() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = ReproduceArgs::defaults(dir.path().to_path_buf());
    args.seeds = 3;
    args.samples = 1500;
    args.period = 15.0;
    args.grid = 5;
    args.catenary_step = 0.02;
    let r = reproduce::compute(&args).unwrap();

    // Figs. 5-6: the fused region (the intersection) is never larger than either single one.
    let mut both = 0;
    for p in &r.regions.grid {
        let (Some(l), Some(a)) = (p.lengths.measure, p.angles.measure) else {
            continue;
        };
        both += 1;
        let f = p
            .fusion
            .measure
            .expect("fused region bounded where both are");
        assert!(
            f <= l * (1.0 + 1e-9) && f <= a * (1.0 + 1e-9),
            "{:?}",
            p.pose
        );
    }
    assert_eq!(both, 25);
    let g = r.regions.gain.unwrap();
    assert!(
        g.max <= 1.0 + 1e-9 && g.min < 0.6 && g.median < 0.95,
        "{g:?}"
    );
    let c = r.regions.closeup.as_ref().unwrap();
    assert!(c.fusion.measure.unwrap() < c.lengths.measure.unwrap().min(c.angles.measure.unwrap()));

    // Tables I-II (simulated). What the simulation honestly shows: with the paper's error
    // sources (offsets of ~1 cm and ~2° drawn once per run), the fusion is not better than
    // lengths only on every seed, but it is never worse than the worse single sensor, and
    // on average over seeds it is within 10 % of the lengths-only rms or better.
    let e = &r.experiment;
    assert_eq!(e.table.len(), 3);
    let m = &e.mean_over_seeds;
    for (rms, name) in [
        (|x: &reproduce::Row| x.raw_rms_cm) as fn(&reproduce::Row) -> f64,
        |x| x.aligned_rms_cm,
    ]
    .into_iter()
    .zip(["raw", "aligned"])
    {
        let (l, a, f) = (rms(&m[0]), rms(&m[1]), rms(&m[2]));
        assert!(f <= l.max(a), "{name}: fusion {f} > worst single {l}, {a}");
        assert!(f <= 1.1 * l, "{name}: fusion {f} vs lengths {l}");
        // Errors of the size of the simulated sources (cm), not runaway.
        assert!(l < 5.0 && a < 8.0 && f < 5.0, "{name}: {l} {a} {f}");
    }

    // Cable model: the paper's worst case ≈ 0.21° at a 2 N minimum tension, stretch < 0.5 mm.
    let cat = &r.catenary;
    let two = cat
        .paper_rows
        .iter()
        .find(|row| row.case.contains("≥ 2 N"))
        .unwrap();
    assert!(
        (0.15..=0.30).contains(&two.angle_error_deg),
        "{}",
        two.angle_error_deg
    );
    assert!(cat.stretch_10n_mm < 0.5 && cat.stretch_10n_mm > 0.0);
    // The large cable: straight-cable model is off by more than 0.5° at 300 N.
    assert!(cat.cogiro_rows[1].angle_error_deg > 0.5);

    // The files.
    for f in [
        "fig5_regions.svg",
        "fig6_closeup.svg",
        "fig7_8_trajectory.svg",
        "regions.json",
    ] {
        let text = std::fs::read_to_string(dir.path().join(f)).unwrap();
        assert!(!text.is_empty(), "{f}");
        // Every figure also as PNG, at twice the SVG's size (decoded by the png crate
        // through tiny-skia, not by the renderer that wrote it).
        if let Some(stem) = f.strip_suffix(".svg") {
            let width: f64 = text
                .split_once("width=\"")
                .and_then(|(_, rest)| rest.split_once('"'))
                .and_then(|(w, _)| w.parse().ok())
                .expect("the SVG states its width");
            let bytes = std::fs::read(dir.path().join(format!("{stem}.png"))).unwrap();
            let png = resvg::tiny_skia::Pixmap::decode_png(&bytes).expect("a PNG");
            assert_eq!(f64::from(png.width()), (2.0 * width).ceil(), "{f}");
        }
    }
    let md = reproduce::readme(&r, &args);
    assert!(md.contains("](fig5_regions.png)") && md.contains("| fusion |"));
}

#[test]
fn bad_arguments_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = ReproduceArgs::defaults(dir.path().to_path_buf());
    args.seeds = 0;
    assert!(matches!(
        reproduce::compute(&args),
        Err(cdpm_cli::error::CliError::Log(
            cdpm_cli::error::LogError::Usage(_)
        ))
    ));
    let mut args = ReproduceArgs::defaults(dir.path().to_path_buf());
    args.catenary_step = f64::NAN;
    assert!(matches!(
        reproduce::compute(&args),
        Err(cdpm_cli::error::CliError::Log(
            cdpm_cli::error::LogError::Usage(_)
        ))
    ));
}
