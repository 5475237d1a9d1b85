//! `DynRobot::filter_stream`: the filter fed in pieces (one sample at a time, and in
//! uneven chunks) gives the batch filter's output bit for bit, through dropouts, a gap, a
//! refused sample and a re-initialisation; readings of a sensor the robot lacks are refused.

mod support {
    pub mod tracking_sim;
}

use cdpm_analysis::Readings;
use cdpm_analysis::{FilterInput, FilterOutput};
use cdpm_core::nalgebra::Vector3;
use cdpm_core::{FilterOptions, FilterStatus};
use support::tracking_sim::{COGIRO, Dropouts, Parabola, robot, simulate};

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Samples `k0..k1` of `input`.
fn slice<'a>(input: &FilterInput<'a>, m: usize, k0: usize, k1: usize) -> FilterInput<'a> {
    let cut = |a: Option<&'a [f64]>, w: usize| a.map(|a| &a[k0 * w..k1 * w]);
    FilterInput {
        readings: Readings {
            samples: k1 - k0,
            lengths: cut(input.readings.lengths, m),
            theta: cut(input.readings.theta, m),
            phi: cut(input.readings.phi, m),
            attitude: cut(input.readings.attitude, 3),
            tilt: cut(input.readings.tilt, 2),
        },
        times: &input.times[k0..k1],
        ..*input
    }
}

fn append(all: &mut FilterOutput, o: FilterOutput) {
    all.poses.extend(o.poses);
    all.twists.extend(o.twists);
    all.covariance.extend(o.covariance);
    all.status.extend(o.status);
    all.used.extend(o.used);
    all.rejected.extend(o.rejected);
    all.rejected_attitude.extend(o.rejected_attitude);
    all.rejected_tilt.extend(o.rejected_tilt);
    all.errors.extend(o.errors);
}

fn same(a: &FilterOutput, b: &FilterOutput) {
    assert_eq!(bits(&a.poses), bits(&b.poses));
    assert_eq!(bits(&a.twists), bits(&b.twists));
    assert_eq!(bits(&a.covariance), bits(&b.covariance));
    assert_eq!(a.status, b.status);
    assert_eq!(a.used, b.used);
    assert_eq!(a.rejected, b.rejected);
    assert_eq!(a.errors, b.errors);
}

#[test]
fn the_stream_in_pieces_is_the_batch_filter() {
    let robot = robot(COGIRO);
    let motion = Parabola::cogiro();
    let drop = Dropouts {
        p_drop: 0.02,
        gap: 120..160,
    };
    let mut log = simulate(&robot, &motion, 300, 1e-3, &drop, 11);
    // A sample back in time (refused) and, from sample 230, the platform 1.5 m away (a
    // spliced log: rejected, then re-initialised).
    log.times[200] = 0.0;
    let mut shifted = motion;
    shifted.p0 += Vector3::new(1.5, 0.0, 0.0);
    let late = simulate(&robot, &shifted, 300, 1e-3, &drop, 12);
    let m = robot.cables();
    for j in 230 * m..300 * m {
        log.lengths[j] = late.lengths[j];
        log.phi[j] = late.phi[j];
        log.theta.as_mut().unwrap()[j] = late.theta.as_ref().unwrap()[j];
    }
    let input = log.filter_input(FilterOptions::default());
    let batch = robot.filter(&input).unwrap();
    assert!(batch.errors[200].is_some());
    assert!(batch.status.contains(&Some(FilterStatus::Reinitialised)));
    for chunks in [vec![1; 300], vec![7, 1, 50, 2, 100, 140]] {
        let mut stream = robot.filter_stream(input.x0, input.options).unwrap();
        let mut all = FilterOutput::default();
        let mut k0 = 0;
        for c in chunks {
            let part = stream.update(&slice(&input, m, k0, k0 + c)).unwrap();
            append(&mut all, part);
            k0 += c;
        }
        same(&all, &batch);
    }
}

#[test]
fn readings_of_a_sensor_the_robot_lacks_are_refused() {
    let robot = robot(COGIRO);
    let x0 = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    let mut stream = robot.filter_stream(&x0, FilterOptions::default()).unwrap();
    let m = robot.cables();
    let nan = vec![f64::NAN; m];
    let input = FilterInput {
        readings: Readings {
            samples: 1,
            lengths: Some(&nan),
            theta: None,
            phi: None,
            attitude: Some(&[0.0, 0.0, 0.0]),
            tilt: None,
        },
        times: &[0.0],
        x0: &x0,
        options: FilterOptions::default(),
    };
    let e = stream.update(&input).unwrap_err().to_string();
    assert!(e.contains("attitude") && e.contains("robot file"), "{e}");
    // A wrong shape is an error too, and the stream goes on afterwards.
    let short = FilterInput {
        readings: Readings {
            lengths: Some(&nan[..m - 1]),
            attitude: None,
            ..input.readings
        },
        ..input
    };
    assert!(stream.update(&short).is_err());
    assert!(
        robot
            .filter_stream(&x0[..5], FilterOptions::default())
            .is_err()
    );
}
