//! The clarabel trust-region step against analytic minimisers, and its failures reported.

use optimizer::search::refine::{Quadratic, RefineError, trust_region_step};

fn quad(h: &[f64], g: &[f64]) -> Quadratic {
    Quadratic {
        c: 0.0,
        g: g.to_vec(),
        h: h.to_vec(),
    }
}

fn close(a: &[f64], b: &[f64], tol: f64) {
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() < tol, "{a:?} vs {b:?}");
    }
}

#[test]
fn the_step_lands_on_the_minimiser_of_a_box_constrained_quadratic_within_1e_6() {
    // m(d) = (d0 - 2)^2 + 2 (d1 - 1)^2 (H = diag(2, 4), g = (-4, -4)) from x0 = 0, box
    // [-1, 1.5] x [-1, 0.5], a trust region that does not bind: separable, so the minimiser is
    // the clamped unconstrained one, (1.5, 0.5).
    let q = quad(&[2.0, 0.0, 0.0, 4.0], &[-4.0, -4.0]);
    let s = trust_region_step(&q, &[0.0, 0.0], &[-1.0, -1.0], &[1.5, 0.5], 10.0).unwrap();
    close(&s.x, &[1.5, 0.5], 1e-6);
    // Predicted decrease: m(0) - m(1.5, 0.5) = 0 - (-4·1.5 - 4·0.5 + 1.5² + 2·0.5²) = 5.25.
    assert!((s.predicted_decrease - 5.25).abs() < 1e-6);
}

#[test]
fn the_step_lands_on_the_trust_region_minimiser_within_1e_6() {
    // m(d) = ½|d|² - (3, 4)·d: unconstrained minimiser (3, 4) at distance 5; with radius 1 the
    // minimiser is (3, 4)/5 (the ball's boundary point along the gradient).
    let q = quad(&[1.0, 0.0, 0.0, 1.0], &[-3.0, -4.0]);
    let big = [100.0, 100.0];
    let s = trust_region_step(&q, &[0.0, 0.0], &[-100.0, -100.0], &big, 1.0).unwrap();
    close(&s.x, &[0.6, 0.8], 1e-6);
    // Both bind: radius 1 and x1 <= 0.5. On the ball the minimiser with x1 = 0.5 has
    // x0 = sqrt(1 - 0.25); the KKT point is (sqrt(0.75), 0.5).
    let s = trust_region_step(&q, &[0.0, 0.0], &[-100.0, -100.0], &[100.0, 0.5], 1.0).unwrap();
    close(&s.x, &[0.75f64.sqrt(), 0.5], 1e-6);
    // A linear model (H = 0) goes to the boundary along -g.
    let q = quad(&[0.0; 4], &[-3.0, -4.0]);
    let s = trust_region_step(&q, &[0.2, 0.2], &[-100.0, -100.0], &big, 0.5).unwrap();
    close(&s.x, &[0.2 + 0.3, 0.2 + 0.4], 1e-6);
}

#[test]
fn an_infeasible_subproblem_is_reported() {
    // The box [2, 3]^2 lies farther than the radius 0.5 from x0 = 0.
    let q = quad(&[1.0, 0.0, 0.0, 1.0], &[0.0, 0.0]);
    let e = trust_region_step(&q, &[0.0, 0.0], &[2.0, 2.0], &[3.0, 3.0], 0.5).unwrap_err();
    assert!(matches!(e, RefineError::Infeasible(_)), "{e}");
    // An empty box.
    let e = trust_region_step(&q, &[0.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.5).unwrap_err();
    assert!(matches!(e, RefineError::Infeasible(_)), "{e}");
}

#[test]
fn degenerate_subproblems_are_reported() {
    let lo = [-1.0, -1.0];
    let hi = [1.0, 1.0];
    let q = quad(&[1.0, 0.0, 0.0, -1.0], &[0.0, 0.0]);
    let e = trust_region_step(&q, &[0.0, 0.0], &lo, &hi, 0.5).unwrap_err();
    assert!(matches!(e, RefineError::Degenerate(_)), "non-convex: {e}");
    let q = quad(&[1.0, 0.0, 0.0, f64::NAN], &[0.0, 0.0]);
    let e = trust_region_step(&q, &[0.0, 0.0], &lo, &hi, 0.5).unwrap_err();
    assert!(matches!(e, RefineError::Degenerate(_)), "NaN: {e}");
    let q = quad(&[1.0, 0.0, 0.0, 1.0], &[0.0, 0.0]);
    let e = trust_region_step(&q, &[0.0, 0.0], &lo, &hi, 0.0).unwrap_err();
    assert!(matches!(e, RefineError::Degenerate(_)), "zero radius: {e}");
    let e = trust_region_step(&q, &[0.0], &lo, &hi, 0.5).unwrap_err();
    assert!(matches!(e, RefineError::Degenerate(_)), "dimensions: {e}");
}
