//! χ² and normal quantiles against SciPy's values (scipy.stats.chi2.ppf, norm.ppf).

use cdpm_core::{chi2_quantile, normal_quantile};

#[test]
fn normal_quantile_matches_scipy() {
    for (p, z) in [
        (0.5f64, 0.0f64),
        (0.975, 1.959_963_984_540_054),
        (0.999, 3.090_232_306_167_813_5),
        (0.01, -2.326_347_874_040_841),
        (1e-6, -4.753_424_308_822_899),
    ] {
        let got = normal_quantile(p);
        assert!(
            (got - z).abs() <= 1e-8 * (1.0 + z.abs()),
            "p {p}: {got} vs {z}"
        );
    }
    assert!(normal_quantile(1.5f64).is_nan());
    assert_eq!(normal_quantile(1.0f64), f64::INFINITY);
}

#[test]
fn chi2_quantile_matches_scipy() {
    // (dof, p, scipy.stats.chi2.ppf(p, dof))
    for (k, p, x) in [
        (1, 0.999f64, 10.827_566_170_662_733f64),
        (2, 0.999, 13.815_510_557_964_274),
        (3, 0.999, 16.266_236_196_238_13),
        (10, 0.95, 18.307_038_053_275_146),
        (18, 0.999, 42.312_396_331_679_96),
        (40, 0.9999, 82.062_293_835_344_52),
        (3, 0.9999, 21.107_513_466_160_444),
        (4, 0.9999, 23.512_742_444_991_076),
        (200, 0.99, 249.445_122_981_441_6),
    ] {
        let got = chi2_quantile(k, p);
        // The documented accuracy of the Wilson–Hilferty approximation.
        let tol = match k {
            1 | 2 => 1e-8,
            3..=9 => 0.035,
            10..=29 => 0.012,
            _ => 0.004,
        };
        assert!((got / x - 1.0).abs() < tol, "dof {k} p {p}: {got} vs {x}");
    }
    assert_eq!(chi2_quantile(0, 0.999f64), 0.0);
    let f = chi2_quantile(18, 0.999f32);
    assert!((f / 42.312_4 - 1.0).abs() < 0.01);
}

#[test]
fn a_minimum_that_does_not_fit_the_sigma_is_told() {
    use cdpm_core::nalgebra::Vector3;
    use cdpm_core::{Method, Pose, SolverOptions, catalog};
    let robot = catalog::cogiro::<f64>().unwrap();
    let truth = Pose::from_position(Vector3::new(0.3, -0.2, 1.1));
    let mut z = robot.measure(&truth).unwrap();
    let opts = SolverOptions::default();
    let (_, report) = robot.solve(&z, Method::Fusion, &truth, &opts).unwrap();
    assert!(report.converged() && report.fits(0.999));
    // One cable 30 σ off: the solve still converges, but not to something the σ explain.
    z.length[3] += 30.0 * robot.sensors()[3].length.unwrap();
    let (_, report) = robot.solve(&z, Method::Fusion, &truth, &opts).unwrap();
    assert!(report.converged(), "{report:?}");
    assert!(
        !report.fits(0.999),
        "cost {} for {} measurements",
        report.cost,
        report.measurements
    );
}
