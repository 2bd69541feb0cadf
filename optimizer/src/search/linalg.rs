//! The small dense linear algebra the optimiser needs: a symmetric eigendecomposition (cyclic
//! Jacobi) for CMA-ES and the surrogate's convexification, and a Householder-QR least-squares
//! solve for the surrogate fit. Matrices are row-major `Vec<f64>` of `n × n` (or `m × p`).

/// Eigenvalues and eigenvectors of the symmetric `n × n` matrix `a` (row-major; only its
/// symmetric part matters). Returns `(values, vectors)` with eigenvector `k` in column `k` of
/// `vectors` (row-major), so `a = V diag(values) Vᵀ`.
pub fn sym_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    assert_eq!(a.len(), n * n, "sym_eigen: a is not n × n");
    let mut m: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = (k / n, k % n);
            0.5 * (a[i * n + j] + a[j * n + i])
        })
        .collect();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i * n + j] * m[i * n + j])
            .sum();
        let diag: f64 = (0..n).map(|i| m[i * n + i] * m[i * n + i]).sum();
        if off <= 1e-30 * diag.max(f64::MIN_POSITIVE) || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = m[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let app = m[p * n + p];
                let aqq = m[q * n + q];
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let mkp = m[k * n + p];
                    let mkq = m[k * n + q];
                    m[k * n + p] = c * mkp - s * mkq;
                    m[k * n + q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let mpk = m[p * n + k];
                    let mqk = m[q * n + k];
                    m[p * n + k] = c * mpk - s * mqk;
                    m[q * n + k] = s * mpk + c * mqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| m[i * n + i]).collect(), v)
}

/// Why a least-squares problem has no unique solution.
#[derive(Clone, Debug, PartialEq)]
pub struct RankDeficient {
    /// Numerical rank found.
    pub rank: usize,
    /// Columns.
    pub columns: usize,
}

/// The least-squares solution of `a x ≈ b` (`a` is `m × p` row-major, m ≥ p) by Householder QR
/// on column-scaled `a`. A column whose pivot falls below `1e-10` of the largest is rank
/// deficiency: no unique fit, reported as an error.
pub fn least_squares(a: &[f64], b: &[f64], m: usize, p: usize) -> Result<Vec<f64>, RankDeficient> {
    assert_eq!(a.len(), m * p);
    assert_eq!(b.len(), m);
    if m < p {
        return Err(RankDeficient {
            rank: m,
            columns: p,
        });
    }
    // Column scaling keeps features of different magnitude comparable.
    let scale: Vec<f64> = (0..p)
        .map(|j| {
            let s = (0..m).map(|i| a[i * p + j].powi(2)).sum::<f64>().sqrt();
            if s > 0.0 { s } else { 1.0 }
        })
        .collect();
    let mut r: Vec<f64> = (0..m * p).map(|k| a[k] / scale[k % p]).collect();
    let mut y = b.to_vec();
    let mut diag = vec![0.0; p];
    for k in 0..p {
        let norm = (k..m).map(|i| r[i * p + k].powi(2)).sum::<f64>().sqrt();
        if norm == 0.0 {
            diag[k] = 0.0;
            continue;
        }
        let alpha = if r[k * p + k] > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (k..m).map(|i| r[i * p + k]).collect();
        v[0] -= alpha;
        let vnorm2: f64 = v.iter().map(|x| x * x).sum();
        if vnorm2 > 0.0 {
            for j in k..p {
                let dot: f64 = (k..m).map(|i| v[i - k] * r[i * p + j]).sum();
                let f = 2.0 * dot / vnorm2;
                for i in k..m {
                    r[i * p + j] -= f * v[i - k];
                }
            }
            let dot: f64 = (k..m).map(|i| v[i - k] * y[i]).sum();
            let f = 2.0 * dot / vnorm2;
            for i in k..m {
                y[i] -= f * v[i - k];
            }
        }
        diag[k] = r[k * p + k];
    }
    let biggest = diag.iter().fold(0.0f64, |acc, d| acc.max(d.abs()));
    let rank = diag
        .iter()
        .filter(|d| d.abs() > 1e-10 * biggest && biggest > 0.0)
        .count();
    if rank < p {
        return Err(RankDeficient { rank, columns: p });
    }
    let mut x = vec![0.0; p];
    for k in (0..p).rev() {
        let s: f64 = (k + 1..p).map(|j| r[k * p + j] * x[j]).sum();
        x[k] = (y[k] - s) / r[k * p + k];
    }
    Ok(x.iter().zip(&scale).map(|(x, s)| x / s).collect())
}

/// Euclidean norm.
pub fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Euclidean distance.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_reconstructs_a_symmetric_matrix() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 1.0];
        let (w, v) = sym_eigen(&a, 3);
        for i in 0..3 {
            for j in 0..3 {
                let r: f64 = (0..3).map(|k| v[i * 3 + k] * w[k] * v[j * 3 + k]).sum();
                assert!((r - a[i * 3 + j]).abs() < 1e-12, "{i} {j}: {r}");
            }
        }
    }

    #[test]
    fn least_squares_recovers_an_exact_fit_and_reports_rank_deficiency() {
        // b = 1 + 2 x - 3 x^2 on 5 points.
        let xs = [-1.0, -0.5, 0.0, 0.5, 1.0];
        let a: Vec<f64> = xs.iter().flat_map(|&x| [1.0, x, x * x]).collect();
        let b: Vec<f64> = xs.iter().map(|&x| 1.0 + 2.0 * x - 3.0 * x * x).collect();
        let c = least_squares(&a, &b, 5, 3).unwrap();
        for (got, want) in c.iter().zip([1.0, 2.0, -3.0]) {
            assert!((got - want).abs() < 1e-12);
        }
        let a: Vec<f64> = xs.iter().flat_map(|&x| [1.0, x, 2.0 * x]).collect();
        assert_eq!(
            least_squares(&a, &b, 5, 3),
            Err(RankDeficient {
                rank: 2,
                columns: 3
            })
        );
    }
}
