//! The tabulated reference against closed forms: exact where the interpolant's degree
//! allows, second-order convergence of the position-only spline's acceleration.

use stage_model::tabulated::{AxisTable, TableError, Tabulated};
use stage_model::trajectory::{PointToPoint, Trajectory};

/// Irregular row times on [0, 1].
fn times(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let u = i as f64 / (n - 1) as f64;
            u + 0.3 * u * (1.0 - u) * (7.0 * u).sin() / 7.0
        })
        .collect()
}

#[test]
fn the_quintic_hermite_is_exact_for_a_quintic() {
    // q = 1e-3 (1 + 2t - t^2 + 3t^3 - 4t^4 + 5t^5), with its derivatives
    let c = [1.0, 2.0, -1.0, 3.0, -4.0, 5.0].map(|c| 1e-3 * c);
    let q = |t: f64, k: usize| -> f64 {
        (k..6)
            .map(|j| {
                let falling: f64 = ((j - k + 1)..=j).map(|f| f as f64).product();
                c[j] * falling * t.powi((j - k) as i32)
            })
            .sum()
    };
    let t = times(7);
    let table = AxisTable {
        position: t.iter().map(|t| q(*t, 0)).collect(),
        velocity: Some(t.iter().map(|t| q(*t, 1)).collect()),
        acceleration: Some(t.iter().map(|t| q(*t, 2)).collect()),
    };
    let r = Tabulated::new(t, [None, Some(table), None]).unwrap();
    for i in 0..=100 {
        let s = i as f64 / 100.0;
        let e = r.eval(s);
        for k in 0..6 {
            let want = q(s, k);
            // coefficients up to 1e-2 / h^5 with h ~ 0.17 recombined: 1e-12 relative to the
            // largest term of derivative k
            let scale: f64 = 1e-3 * 120.0 * 5.0 * 30.0;
            assert!(
                (e.d[k][1] - want).abs() <= 1e-11 * scale,
                "t = {s}, derivative {k}: {} vs {want}",
                e.d[k][1]
            );
        }
        assert_eq!(e.d[6][1], 0.0);
        assert_eq!(e.d[0][0], 0.0);
    }
}

#[test]
fn the_cubic_hermite_is_exact_for_a_cubic_and_c1() {
    let q = |t: f64| [t * t * t - t, 3.0 * t * t - 1.0, 6.0 * t];
    let t = times(5);
    let table = AxisTable {
        position: t.iter().map(|t| 0.1 * q(*t)[0]).collect(),
        velocity: Some(t.iter().map(|t| 0.1 * q(*t)[1]).collect()),
        acceleration: None,
    };
    let r = Tabulated::new(t, [Some(table), None, None]).unwrap();
    for i in 0..=50 {
        let s = i as f64 / 50.0;
        let m = r.motion(s);
        for k in 0..3 {
            assert!((m[k][0] - 0.1 * q(s)[k]).abs() <= 1e-14, "t = {s}, k = {k}");
        }
    }
}

#[test]
fn the_position_spline_converges_at_second_order_to_a_rest_to_rest_move() {
    // the degree-9 smoothstep move of 20 mm in 0.5 s, in closed form; the spline through its
    // positions alone, clamped at rest at both ends, has an acceleration error O(h^2)
    let mv = PointToPoint {
        from: [0.0; 3],
        to: [0.02, 0.0, 0.0],
        start: 0.0,
        duration: 0.5,
    };
    let max_error = |rows: usize| {
        let t: Vec<f64> = (0..rows)
            .map(|i| 0.5 * i as f64 / (rows - 1) as f64)
            .collect();
        let x = AxisTable {
            position: t.iter().map(|t| mv.eval(*t).d[0][0]).collect(),
            velocity: None,
            acceleration: None,
        };
        let r = Tabulated::new(t, [Some(x), None, None]).unwrap();
        let mut worst = [0.0_f64; 3];
        for i in 0..=2000 {
            let s = 0.5 * i as f64 / 2000.0;
            let (got, want) = (r.motion(s), mv.motion(s));
            for k in 0..3 {
                worst[k] = worst[k].max((got[k][0] - want[k][0]).abs());
            }
        }
        worst
    };
    let coarse = max_error(51);
    let fine = max_error(101);
    // the peak acceleration is 0.17 m/s^2; at 10 ms rows the spline is within 1 %
    assert!(coarse[2] < 2e-3, "{coarse:?}");
    for k in 0..3 {
        let ratio = coarse[k] / fine[k];
        assert!(
            ratio > 3.5,
            "derivative {k}: ratio {ratio} ({coarse:?} / {fine:?})"
        );
    }
    // and the reference is continuous in q'' across the rows (C2): the values 1 ns either
    // side differ by 2 ns times the next derivative (|q''| < 0.6, |q'''| < 10 here)
    let t: Vec<f64> = (0..11).map(|i| 0.05 * i as f64).collect();
    let x = AxisTable {
        position: t.iter().map(|t| mv.eval(*t).d[0][0]).collect(),
        ..AxisTable::default()
    };
    let r = Tabulated::new(t.clone(), [Some(x), None, None]).unwrap();
    for ti in &t[1..10] {
        let (l, rr) = (r.motion(ti - 1e-9), r.motion(ti + 1e-9));
        assert!((l[2][0] - rr[2][0]).abs() < 1e-7, "q'' jumps at {ti}");
        assert!(
            (l[1][0] - rr[1][0]).abs() < 5e-9,
            "q' jumps at {ti}: {l:?} {rr:?}"
        );
    }
    // at rest at both ends
    assert_eq!(r.motion(0.0)[1][0], 0.0);
    assert!(r.motion(0.5)[1][0].abs() < 1e-15);
    assert_eq!(r.motion(0.7)[0][0], 0.02);
}

#[test]
fn bad_tables_are_refused_naming_the_row() {
    let x = |p: Vec<f64>| AxisTable {
        position: p,
        ..AxisTable::default()
    };
    let err = |t: Vec<f64>, a: AxisTable| Tabulated::new(t, [Some(a), None, None]).unwrap_err();
    assert_eq!(err(vec![0.0], x(vec![0.0])), TableError::Rows { rows: 1 });
    assert_eq!(
        err(vec![0.0, 0.1, 0.1], x(vec![0.0; 3])),
        TableError::Time { row: 2, time: 0.1 }
    );
    assert!(matches!(
        err(vec![0.0, 0.1], x(vec![0.0, 2.0])),
        TableError::Value {
            row: 1,
            column: "position",
            ..
        }
    ));
    assert!(matches!(
        err(vec![0.0, 0.1], x(vec![0.0])),
        TableError::Length {
            got: 1,
            rows: 2,
            ..
        }
    ));
    let no_velocity = AxisTable {
        position: vec![0.0; 2],
        velocity: None,
        acceleration: Some(vec![0.0; 2]),
    };
    assert_eq!(
        err(vec![0.0, 0.1], no_velocity),
        TableError::AccelerationWithoutVelocity { axis: 0 }
    );
    assert_eq!(
        Tabulated::new(vec![0.0, 1.0], [None, None, None]).unwrap_err(),
        TableError::NoAxis
    );
    let shown = err(vec![0.0, f64::NAN], x(vec![0.0; 2])).to_string();
    assert_eq!(
        shown,
        "row 1: time NaN must be finite, >= 0 and greater than the row before"
    );
}
