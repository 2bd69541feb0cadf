//! Trust-region refinement with a convex quadratic surrogate, its step solved by clarabel.
//!
//! 1. [`fit_quadratic`]: the quadratic `m(d) = c + gᵀd + ½ dᵀH d` in `d = x − x0` fitted by
//!    least squares (Householder QR) to evaluated points near the incumbent `x0`. Too few points
//!    or a rank-deficient design is an error ([`RefineError::Degenerate`]).
//! 2. [`convexify`]: `H` projected onto the positive-semidefinite cone (negative eigenvalues
//!    set to zero), so that the surrogate is convex.
//! 3. [`trust_region_step`]: `min m(d)` subject to `lo ≤ x0 + d ≤ hi` and `‖d‖₂ ≤ r`, a conic
//!    program with one second-order cone, solved by clarabel. A problem with no feasible point
//!    ([`RefineError::Infeasible`]), non-finite or non-convex data, or a solver failure is
//!    reported as an error, never a panic.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
    SupportedConeT::SecondOrderConeT,
};

use crate::search::linalg::{least_squares, sym_eigen};

/// Why a refinement step could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RefineError {
    /// The box and the trust region do not intersect.
    #[error("infeasible trust-region subproblem: {0}")]
    Infeasible(String),
    /// The data cannot define a unique convex subproblem (too few points, rank deficiency,
    /// non-finite numbers, a non-positive radius, a non-convex Hessian).
    #[error("degenerate trust-region subproblem: {0}")]
    Degenerate(String),
    /// clarabel stopped without a solution.
    #[error("clarabel failed: {0}")]
    Solver(String),
}

/// A quadratic `m(d) = c + gᵀd + ½ dᵀH d` (H row-major n × n, symmetric).
#[derive(Clone, Debug, PartialEq)]
pub struct Quadratic {
    /// Constant.
    pub c: f64,
    /// Gradient at d = 0.
    pub g: Vec<f64>,
    /// Hessian.
    pub h: Vec<f64>,
}

impl Quadratic {
    /// Dimension.
    pub fn dim(&self) -> usize {
        self.g.len()
    }

    /// m(d).
    pub fn eval(&self, d: &[f64]) -> f64 {
        let n = self.dim();
        let mut v = self.c;
        for i in 0..n {
            v += self.g[i] * d[i];
            for j in 0..n {
                v += 0.5 * d[i] * self.h[i * n + j] * d[j];
            }
        }
        v
    }
}

/// Number of coefficients of a full quadratic in n variables.
pub fn quadratic_terms(n: usize) -> usize {
    1 + n + n * (n + 1) / 2
}

/// Least-squares fit of a quadratic in `d = x − center` to `(points, values)`. The design is
/// scaled by `scale` (a typical |d|) for conditioning.
pub fn fit_quadratic(
    points: &[Vec<f64>],
    values: &[f64],
    center: &[f64],
    scale: f64,
) -> Result<Quadratic, RefineError> {
    let n = center.len();
    let p = quadratic_terms(n);
    let m = points.len();
    if m != values.len() {
        return Err(RefineError::Degenerate(format!(
            "{m} points but {} values",
            values.len()
        )));
    }
    if m < p {
        return Err(RefineError::Degenerate(format!(
            "{m} points cannot determine the {p} coefficients of a quadratic in {n} variables"
        )));
    }
    if !(scale.is_finite() && scale > 0.0) {
        return Err(RefineError::Degenerate(format!("scale {scale}")));
    }
    if values.iter().any(|v| !v.is_finite())
        || points
            .iter()
            .flatten()
            .chain(center)
            .any(|v| !v.is_finite())
    {
        return Err(RefineError::Degenerate("non-finite point or value".into()));
    }
    let mut a = Vec::with_capacity(m * p);
    for x in points {
        let d: Vec<f64> = x.iter().zip(center).map(|(x, c)| (x - c) / scale).collect();
        a.push(1.0);
        a.extend_from_slice(&d);
        for i in 0..n {
            for j in i..n {
                a.push(if i == j {
                    0.5 * d[i] * d[i]
                } else {
                    d[i] * d[j]
                });
            }
        }
    }
    let coef = least_squares(&a, values, m, p).map_err(|e| {
        RefineError::Degenerate(format!(
            "the {m} points span only rank {} of the {} quadratic terms",
            e.rank, e.columns
        ))
    })?;
    let c = coef[0];
    let g: Vec<f64> = coef[1..=n].iter().map(|v| v / scale).collect();
    let mut h = vec![0.0; n * n];
    let mut k = n + 1;
    for i in 0..n {
        for j in i..n {
            let v = coef[k] / (scale * scale);
            h[i * n + j] = v;
            h[j * n + i] = v;
            k += 1;
        }
    }
    Ok(Quadratic { c, g, h })
}

/// The quadratic with its Hessian projected onto the PSD cone (negative eigenvalues → 0).
/// Returns the projected model and the most negative eigenvalue removed (0 if none).
pub fn convexify(q: &Quadratic) -> (Quadratic, f64) {
    let n = q.dim();
    let (w, v) = sym_eigen(&q.h, n);
    let most_negative = w.iter().fold(0.0f64, |a, &l| a.min(l));
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] = (0..n)
                .map(|k| v[i * n + k] * w[k].max(0.0) * v[j * n + k])
                .sum();
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            let s = 0.5 * (h[i * n + j] + h[j * n + i]);
            h[i * n + j] = s;
            h[j * n + i] = s;
        }
    }
    (
        Quadratic {
            c: q.c,
            g: q.g.clone(),
            h,
        },
        most_negative,
    )
}

/// The solution of one trust-region subproblem.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The new point x0 + d.
    pub x: Vec<f64>,
    /// The step d.
    pub d: Vec<f64>,
    /// m(0) − m(d) ≥ 0: the decrease the model predicts.
    pub predicted_decrease: f64,
    /// clarabel's iterations.
    pub iterations: u32,
}

/// Minimises the convex quadratic `q` (in `d = x − x0`) over `lo ≤ x0 + d ≤ hi`, `‖d‖ ≤ radius`:
///
/// ```text
/// min ½ dᵀH d + gᵀd   s.t.   d + s₁ = hi − x0,  −d + s₂ = x0 − lo,  s₁, s₂ ≥ 0,
///                            (r, d) ∈ SOC(n + 1)
/// ```
pub fn trust_region_step(
    q: &Quadratic,
    x0: &[f64],
    lo: &[f64],
    hi: &[f64],
    radius: f64,
) -> Result<Step, RefineError> {
    let n = x0.len();
    if n == 0 || q.dim() != n || q.h.len() != n * n || lo.len() != n || hi.len() != n {
        return Err(RefineError::Degenerate(format!(
            "dimensions disagree: x0 {n}, gradient {}, Hessian {}, bounds {} and {}",
            q.dim(),
            q.h.len(),
            lo.len(),
            hi.len()
        )));
    }
    if !(radius.is_finite() && radius > 0.0) {
        return Err(RefineError::Degenerate(format!(
            "trust radius {radius}; expected a finite number > 0"
        )));
    }
    let all = q.g.iter().chain(&q.h).chain(x0).chain(lo).chain(hi);
    if let Some(v) = all.clone().find(|v| !v.is_finite()) {
        return Err(RefineError::Degenerate(format!(
            "non-finite data ({v}) in the surrogate or the bounds"
        )));
    }
    if let Some(i) = (0..n).find(|&i| lo[i] > hi[i]) {
        return Err(RefineError::Infeasible(format!(
            "bound {i} is empty: [{}, {}]",
            lo[i], hi[i]
        )));
    }
    let (w, _) = sym_eigen(&q.h, n);
    let scale = w.iter().fold(1.0f64, |a, &l| a.max(l.abs()));
    if let Some(l) = w.iter().find(|&&l| l < -1e-9 * scale) {
        return Err(RefineError::Degenerate(format!(
            "the Hessian has a negative eigenvalue {l:.3e}; convexify the surrogate first"
        )));
    }
    // P: upper triangle of H.
    let mut rows = Vec::new();
    let mut cols = Vec::new();
    let mut vals = Vec::new();
    for j in 0..n {
        for i in 0..=j {
            let v = 0.5 * (q.h[i * n + j] + q.h[j * n + i]);
            if v != 0.0 {
                rows.push(i);
                cols.push(j);
                vals.push(v);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(n, n, rows, cols, vals);
    // A: [I; −I; 0; −I], b: [hi − x0; x0 − lo; r; 0].
    let m = 3 * n + 1;
    let mut rows = Vec::new();
    let mut cols = Vec::new();
    let mut vals = Vec::new();
    for i in 0..n {
        rows.push(i);
        cols.push(i);
        vals.push(1.0);
        rows.push(n + i);
        cols.push(i);
        vals.push(-1.0);
        rows.push(2 * n + 1 + i);
        cols.push(i);
        vals.push(-1.0);
    }
    let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
    let mut b = Vec::with_capacity(m);
    b.extend((0..n).map(|i| hi[i] - x0[i]));
    b.extend((0..n).map(|i| x0[i] - lo[i]));
    b.push(radius);
    b.extend(std::iter::repeat_n(0.0, n));
    let cones = [NonnegativeConeT(2 * n), SecondOrderConeT(n + 1)];
    let settings = DefaultSettings::<f64> {
        verbose: false,
        max_iter: 200,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q.g, &a, &b, &cones, settings)
        .map_err(|e| RefineError::Degenerate(format!("clarabel refused the problem: {e}")))?;
    solver.solve();
    let s = &solver.solution;
    match s.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(RefineError::Infeasible(format!(
                "the box and the ball of radius {radius} around the incumbent do not meet \
                 (clarabel: {:?})",
                s.status
            )));
        }
        other => return Err(RefineError::Solver(format!("{other:?}"))),
    }
    let d: Vec<f64> = s.x.clone();
    if d.iter().any(|v| !v.is_finite()) {
        return Err(RefineError::Solver("non-finite solution".into()));
    }
    // Land exactly inside the box (the interior-point solution may sit 1e-10 outside).
    let x: Vec<f64> = (0..n).map(|i| (x0[i] + d[i]).clamp(lo[i], hi[i])).collect();
    let d: Vec<f64> = (0..n).map(|i| x[i] - x0[i]).collect();
    let predicted_decrease = q.eval(&vec![0.0; n]) - q.eval(&d);
    Ok(Step {
        x,
        d,
        predicted_decrease,
        iterations: s.iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quadratic_is_recovered_from_exact_samples() {
        // f(x) = 1 + (x0 - 0.3)^2 + 2 (x1 - 0.6)^2 + 0.5 x0 x1 around (0.5, 0.5).
        let f =
            |x: &[f64]| 1.0 + (x[0] - 0.3).powi(2) + 2.0 * (x[1] - 0.6).powi(2) + 0.5 * x[0] * x[1];
        let mut pts = Vec::new();
        for i in 0..4 {
            for j in 0..4 {
                pts.push(vec![0.3 + 0.1 * i as f64, 0.35 + 0.1 * j as f64]);
            }
        }
        let vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
        let center = [0.5, 0.5];
        let q = fit_quadratic(&pts, &vals, &center, 0.1).unwrap();
        assert!((q.c - f(&center)).abs() < 1e-10);
        assert!((q.h[0] - 2.0).abs() < 1e-8 && (q.h[3] - 4.0).abs() < 1e-8);
        assert!((q.h[1] - 0.5).abs() < 1e-8);
        let few = fit_quadratic(&pts[..5], &vals[..5], &center, 0.1);
        assert!(matches!(few, Err(RefineError::Degenerate(_))));
    }

    #[test]
    fn convexify_removes_negative_curvature() {
        let q = Quadratic {
            c: 0.0,
            g: vec![0.0, 0.0],
            h: vec![1.0, 0.0, 0.0, -2.0],
        };
        let (c, neg) = convexify(&q);
        assert_eq!(neg, -2.0);
        assert!((c.h[0] - 1.0).abs() < 1e-12 && c.h[3].abs() < 1e-12);
    }
}
