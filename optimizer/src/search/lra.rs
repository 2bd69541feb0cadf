//! Learning-rate adaptation for CMA-ES (LRA-CMA-ES: Nomura, Akimoto & Ono, "CMA-ES with
//! Learning Rate Adaptation: Can CMA-ES with Default Population Size Solve Multimodal and Noisy
//! Problems?", GECCO 2023, arXiv 2304.03473). The mean's and the covariance's learning rates
//! `η_m`, `η_Σ` follow the signal-to-noise ratio of their own updates, estimated from moving
//! averages in the distribution's local coordinates: under a noisy objective the updates point
//! every way from one generation to the next, their SNR drops, and the rates shrink, in place
//! of a larger population or more episodes per candidate. The constants are the paper's
//! (`α = 1.4`, `β_m = 0.1`, `β_Σ = 0.03`, `γ = 0.1`).

use serde::{Deserialize, Serialize};

use crate::search::linalg::sym_eigen;

/// The target SNR per unit learning rate.
const ALPHA: f64 = 1.4;
/// The moving averages' rate for the mean's update.
const BETA_MEAN: f64 = 0.1;
/// The moving averages' rate for the covariance's update.
const BETA_SIGMA: f64 = 0.03;
/// How fast a learning rate moves, per unit of itself.
const GAMMA: f64 = 0.1;

/// The adaptation's state: the two learning rates and the moving averages of the updates (their
/// mean `E` and mean square norm `V`), in the local coordinates of the distribution they left.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LrAdaptation {
    /// The mean's learning rate η_m (at most 1).
    pub eta_mean: f64,
    /// The covariance's learning rate η_Σ (at most 1).
    pub eta_sigma: f64,
    /// Moving average of the mean's update.
    pub e_mean: Vec<f64>,
    /// Moving average of the covariance's update (n × n, row-major, divided by √2).
    pub e_sigma: Vec<f64>,
    /// Moving average of the mean update's squared norm.
    pub v_mean: f64,
    /// Moving average of the covariance update's squared Frobenius norm.
    pub v_sigma: f64,
}

/// The distribution a CMA-ES update started from.
pub struct Before {
    /// The mean.
    pub mean: Vec<f64>,
    /// σ.
    pub sigma: f64,
    /// C, row-major n × n.
    pub cov: Vec<f64>,
    /// C^{-1/2}, row-major n × n.
    pub inv_sqrt_cov: Vec<f64>,
}

/// `a · b` for row-major n × n matrices.
fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            let aik = a[i * n + k];
            for j in 0..n {
                out[i * n + j] += aik * b[k * n + j];
            }
        }
    }
    out
}

fn squared_norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// The SNR estimate of a moving average `e` with mean square norm `v` at rate `beta` (None when
/// the averages do not yet tell signal from noise).
fn snr(e: &[f64], v: f64, beta: f64) -> Option<f64> {
    let e2 = squared_norm(e);
    let s = (e2 - beta / (2.0 - beta) * v) / (v - e2);
    s.is_finite().then_some(s)
}

/// One learning rate moved toward its SNR target, capped at 1.
fn adapted(eta: f64, snr: Option<f64>, beta: f64) -> f64 {
    let Some(snr) = snr else {
        return eta;
    };
    let relative = (snr / ALPHA / eta - 1.0).clamp(-1.0, 1.0);
    (eta * ((GAMMA * eta).min(beta) * relative).exp()).min(1.0)
}

impl LrAdaptation {
    /// Full learning rates and empty averages, for dimension `n`.
    pub fn new(n: usize) -> Self {
        Self {
            eta_mean: 1.0,
            eta_sigma: 1.0,
            e_mean: vec![0.0; n],
            e_sigma: vec![0.0; n * n],
            v_mean: 0.0,
            v_sigma: 0.0,
        }
    }

    /// Rescales the update CMA-ES just made from `before` to (`mean`, `sigma`, `cov`): the mean
    /// moves `η_m` of its step and Σ = σ²C `η_Σ` of its step, with the rates adapted first; σ is
    /// then Σ's geometric-mean scale, corrected by the mean's rate change.
    pub fn apply(&mut self, before: &Before, mean: &mut [f64], sigma: &mut f64, cov: &mut [f64]) {
        let n = mean.len();
        let dm: Vec<f64> = mean.iter().zip(&before.mean).map(|(a, b)| a - b).collect();
        let (s_old, s_new) = (before.sigma * before.sigma, *sigma * *sigma);
        let d_sigma: Vec<f64> = cov
            .iter()
            .zip(&before.cov)
            .map(|(c, c0)| s_new * c - s_old * c0)
            .collect();
        // Local coordinates: Σ_old^{-1/2} = C_old^{-1/2} / σ_old.
        let a: Vec<f64> = before
            .inv_sqrt_cov
            .iter()
            .map(|v| v / before.sigma)
            .collect();
        let loc_dm: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|k| a[i * n + k] * dm[k]).sum())
            .collect();
        let loc_ds: Vec<f64> = matmul(&matmul(&a, &d_sigma, n), &a, n)
            .into_iter()
            .map(|v| v / std::f64::consts::SQRT_2)
            .collect();
        for (e, l) in self.e_mean.iter_mut().zip(&loc_dm) {
            *e = (1.0 - BETA_MEAN) * *e + BETA_MEAN * l;
        }
        for (e, l) in self.e_sigma.iter_mut().zip(&loc_ds) {
            *e = (1.0 - BETA_SIGMA) * *e + BETA_SIGMA * l;
        }
        self.v_mean = (1.0 - BETA_MEAN) * self.v_mean + BETA_MEAN * squared_norm(&loc_dm);
        self.v_sigma = (1.0 - BETA_SIGMA) * self.v_sigma + BETA_SIGMA * squared_norm(&loc_ds);
        let eta_before = self.eta_mean;
        self.eta_mean = adapted(
            self.eta_mean,
            snr(&self.e_mean, self.v_mean, BETA_MEAN),
            BETA_MEAN,
        );
        self.eta_sigma = adapted(
            self.eta_sigma,
            snr(&self.e_sigma, self.v_sigma, BETA_SIGMA),
            BETA_SIGMA,
        );
        for ((m, m0), d) in mean.iter_mut().zip(&before.mean).zip(&dm) {
            *m = m0 + self.eta_mean * d;
        }
        // Σ_old + η_Σ ΔΣ is a convex combination of two positive definite matrices (η_Σ ≤ 1).
        let big: Vec<f64> = before
            .cov
            .iter()
            .zip(&d_sigma)
            .map(|(c0, d)| s_old * c0 + self.eta_sigma * d)
            .collect();
        let (eig, _) = sym_eigen(&big, n);
        let log_sum: f64 = eig.iter().map(|l| l.max(f64::MIN_POSITIVE).ln()).sum();
        let scale = (log_sum / (2.0 * n as f64)).exp();
        for (c, b) in cov.iter_mut().zip(&big) {
            *c = b / (scale * scale);
        }
        *sigma = scale * eta_before / self.eta_mean;
    }
}
