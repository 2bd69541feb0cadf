//! CMA-ES (Hansen 2016, "The CMA Evolution Strategy: A Tutorial") in ask/tell form with explicit,
//! serialisable state, box bounds by mirroring, and IPOP restarts (Auger & Hansen 2005).
//!
//! Defaults follow pycma: population `4 + ⌊3 ln n⌋`, `μ = ⌊λ/2⌋` positive log-weights, the
//! tutorial's learning rates for the step size (CSA) and covariance (rank-one and rank-μ), the
//! `hsig` stall of the rank-one path, and pycma's termination criteria `tolx`, `tolfun`,
//! `tolfunhist`, `conditioncov`, `noeffectaxis`, `noeffectcoord`, `tolupsigma` and `maxiter`.
//! Two deliberate differences: recombination weights are positive only (pycma's default also
//! uses negative, "active", weights), and bounds are handled by mirroring instead of pycma's
//! piecewise-quadratic `BoundTransform` — both keep every proposal inside the box, mirroring is
//! simpler to state.
//!
//! Bounds: the search distribution lives in unbounded genotype space; each sample `g` is
//! evaluated at its phenotype `mirror(g)`, the reflection of `g` into `[lo, hi]` (period
//! `2 (hi − lo)` per coordinate). `tell` updates the distribution with the genotypes, so the
//! update is that of CMA-ES on the function `f ∘ mirror`. The mean is shifted back by whole
//! periods after each update, which changes no phenotype.
//!
//! Randomness: generation `g` of restart `r` draws its normals from the stream
//! `(seed, r, g)` (see [`crate::search::rng`]), so the state is a few vectors and counters, and a state
//! restored from JSON continues exactly as the original would have.

use serde::{Deserialize, Serialize};

use crate::search::linalg::{norm, sym_eigen};
use crate::search::lra::{Before, LrAdaptation};
use crate::search::rng::{Purpose, Stream, stream_seed};

/// Why the CMA-ES state cannot be built or updated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CmaError {
    /// An input that makes no sense (dimension 0, σ ≤ 0, bounds inverted, …).
    #[error("{0}")]
    BadInput(String),
}

/// Box bounds `lo[i] ≤ x[i] ≤ hi[i]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
}

impl Bounds {
    /// The unit box `[0, 1]^n`.
    pub fn unit(n: usize) -> Self {
        Self {
            lo: vec![0.0; n],
            hi: vec![1.0; n],
        }
    }

    /// Checks the bounds are finite, `lo < hi`, and of dimension `n`.
    pub fn check(&self, n: usize) -> Result<(), CmaError> {
        if self.lo.len() != n || self.hi.len() != n {
            return Err(CmaError::BadInput(format!(
                "bounds have {} and {} entries; expected {n}",
                self.lo.len(),
                self.hi.len()
            )));
        }
        for (i, (&lo, &hi)) in self.lo.iter().zip(&self.hi).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(CmaError::BadInput(format!(
                    "bound {i}: [{lo}, {hi}]; expected finite numbers with low < high"
                )));
            }
        }
        Ok(())
    }

    /// The reflection of `x` into the box (identity inside it).
    pub fn mirror(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.lo.iter().zip(&self.hi))
            .map(|(&x, (&lo, &hi))| {
                let w = hi - lo;
                let mut t = (x - lo).rem_euclid(2.0 * w);
                if t > w {
                    t = 2.0 * w - t;
                }
                (lo + t).clamp(lo, hi)
            })
            .collect()
    }

    /// `x` shifted by whole mirror periods `2 (hi − lo)` into `[lo − w, hi + w)`: the same
    /// phenotype.
    fn principal(&self, x: &mut [f64]) {
        for (x, (&lo, &hi)) in x.iter_mut().zip(self.lo.iter().zip(&self.hi)) {
            let w = hi - lo;
            let period = 2.0 * w;
            let shifted = (*x - (lo - w)).rem_euclid(period) + (lo - w);
            if shifted.is_finite() {
                *x = shifted;
            }
        }
    }
}

/// Options (pycma's names where they have one). Zero or `None` means "pycma's default".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaOptions {
    /// Population size λ (0: `4 + ⌊3 ln n⌋`).
    pub popsize: usize,
    /// `tolx`: stop when σ·max(√diag C, |p_c|) < tolx.
    pub tolx: f64,
    /// `tolfun`: stop when the best values of recent generations and the current generation's
    /// values all lie within tolfun.
    pub tolfun: f64,
    /// `tolfunhist`: stop when the best values of recent generations lie within this.
    pub tolfunhist: f64,
    /// `tolconditioncov`: stop when the condition number of C exceeds this.
    pub tolconditioncov: f64,
    /// `tolupsigma`: stop when σ·√max eig(C) has grown by this factor over σ0.
    pub tolupsigma: f64,
    /// `maxiter` (0: `100 + 150 (n + 3)² / √λ`).
    pub maxiter: u64,
    /// Learning-rate adaptation ([`crate::search::lra`], LRA-CMA-ES) on the mean's and covariance's
    /// updates.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub lr_adapt: bool,
}

impl Default for CmaOptions {
    fn default() -> Self {
        Self {
            popsize: 0,
            tolx: 1e-11,
            tolfun: 1e-11,
            tolfunhist: 0.0,
            tolconditioncov: 1e14,
            tolupsigma: 1e20,
            maxiter: 0,
            lr_adapt: false,
        }
    }
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// σ·max(√diag C, |p_c|) < tolx.
    TolX,
    /// The function values stopped changing.
    TolFun,
    /// The best values of recent generations stopped changing.
    TolFunHist,
    /// C is ill-conditioned.
    ConditionCov,
    /// A step of 0.1σ along a principal axis does not change the mean.
    NoEffectAxis,
    /// A step of 0.2σ along a coordinate does not change the mean.
    NoEffectCoord,
    /// σ grew by more than tolupsigma.
    TolUpSigma,
    /// The iteration limit.
    MaxIter,
}

/// The complete state of one CMA-ES run (serialisable; restoring it continues the run exactly).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CmaEs {
    /// Dimension.
    pub n: usize,
    /// Population size λ.
    pub lambda: usize,
    /// Parents μ.
    pub mu: usize,
    /// Recombination weights (μ, positive, summing to 1).
    pub weights: Vec<f64>,
    /// Variance-effective selection mass.
    pub mueff: f64,
    /// Learning rate of the conjugate evolution path.
    pub cs: f64,
    /// Damping of the step size.
    pub damps: f64,
    /// Learning rate of the evolution path p_c.
    pub cc: f64,
    /// Rank-one learning rate.
    pub c1: f64,
    /// Rank-μ learning rate.
    pub cmu: f64,
    /// E‖N(0, I)‖.
    pub chi_n: f64,
    /// Distribution mean (genotype).
    pub mean: Vec<f64>,
    /// Step size.
    pub sigma: f64,
    /// Initial step size.
    pub sigma0: f64,
    /// Covariance matrix, row-major n × n.
    pub cov: Vec<f64>,
    /// Evolution path of C.
    pub pc: Vec<f64>,
    /// Conjugate evolution path of σ.
    pub ps: Vec<f64>,
    /// Box bounds, if any.
    pub bounds: Option<Bounds>,
    /// Options.
    pub options: CmaOptions,
    /// Seed of the sampling streams.
    pub seed: u64,
    /// Which restart this run is (part of the sampling stream's key).
    pub restart: u64,
    /// Generations completed (tells).
    pub generation: u64,
    /// Function evaluations told.
    pub evaluations: u64,
    /// Genotypes asked and not yet told.
    pub pending: Vec<Vec<f64>>,
    /// Best value of each recent generation (newest last).
    pub best_history: Vec<f64>,
    /// Values of the last generation, sorted.
    pub last_values: Vec<f64>,
    /// Best phenotype and value so far.
    pub best: Option<(Vec<f64>, f64)>,
    /// The learning-rate adaptation's state (None: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lra: Option<LrAdaptation>,
}

impl CmaEs {
    /// A run from mean `x0` with step size `sigma0` (in the units of `x`), optional box bounds
    /// (`x0` is mirrored into them), options and sampling seed.
    pub fn new(
        x0: &[f64],
        sigma0: f64,
        bounds: Option<Bounds>,
        options: CmaOptions,
        seed: u64,
    ) -> Result<Self, CmaError> {
        Self::with_restart(x0, sigma0, bounds, options, seed, 0)
    }

    fn with_restart(
        x0: &[f64],
        sigma0: f64,
        bounds: Option<Bounds>,
        options: CmaOptions,
        seed: u64,
        restart: u64,
    ) -> Result<Self, CmaError> {
        let n = x0.len();
        if n == 0 {
            return Err(CmaError::BadInput(
                "dimension 0: nothing to search; expected at least one variable".into(),
            ));
        }
        if !(sigma0.is_finite() && sigma0 > 0.0) {
            return Err(CmaError::BadInput(format!(
                "sigma0 = {sigma0}; expected a finite number > 0"
            )));
        }
        if let Some((i, x)) = x0.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(CmaError::BadInput(format!(
                "x0[{i}] = {x}; expected finite numbers"
            )));
        }
        if let Some(b) = &bounds {
            b.check(n)?;
        }
        let nf = n as f64;
        let lambda = if options.popsize > 0 {
            options.popsize.max(2)
        } else {
            4 + (3.0 * nf.ln()).floor() as usize
        };
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu)
            .map(|i| (lambda as f64 / 2.0 + 0.5).ln() - ((i + 1) as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        let mean = match &bounds {
            Some(b) => b.mirror(x0),
            None => x0.to_vec(),
        };
        let mut cov = vec![0.0; n * n];
        for i in 0..n {
            cov[i * n + i] = 1.0;
        }
        let lra = options.lr_adapt.then(|| LrAdaptation::new(n));
        Ok(Self {
            n,
            lambda,
            mu,
            weights,
            mueff,
            cs,
            damps,
            cc,
            c1,
            cmu,
            chi_n,
            mean,
            sigma: sigma0,
            sigma0,
            cov,
            pc: vec![0.0; n],
            ps: vec![0.0; n],
            bounds,
            options,
            seed,
            restart,
            generation: 0,
            evaluations: 0,
            pending: Vec::new(),
            best_history: Vec::new(),
            last_values: Vec::new(),
            best: None,
            lra,
        })
    }

    /// Eigen-decomposition of C: (B, D) with C = B diag(D²) Bᵀ, D ≥ 0.
    fn eigen(&self) -> (Vec<f64>, Vec<f64>) {
        let (w, b) = sym_eigen(&self.cov, self.n);
        (b, w.iter().map(|&l| l.max(0.0).sqrt()).collect())
    }

    /// The phenotype of a genotype (its mirror image in the bounds).
    pub fn phenotype(&self, g: &[f64]) -> Vec<f64> {
        match &self.bounds {
            Some(b) => b.mirror(g),
            None => g.to_vec(),
        }
    }

    /// The mean's phenotype (pycma's `xfavorite`).
    pub fn mean_phenotype(&self) -> Vec<f64> {
        self.phenotype(&self.mean)
    }

    /// The next population: λ points, all inside the bounds. Asking again before `tell` returns
    /// the same points.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.pending.is_empty() {
            let (b, d) = self.eigen();
            let n = self.n;
            let mut rng = Stream::from_seed(stream_seed(
                self.seed,
                self.restart,
                Purpose::Cma,
                self.generation,
                0,
            ));
            self.pending = (0..self.lambda)
                .map(|_| {
                    let z: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
                    (0..n)
                        .map(|i| {
                            let y: f64 = (0..n).map(|k| b[i * n + k] * d[k] * z[k]).sum();
                            self.mean[i] + self.sigma * y
                        })
                        .collect()
                })
                .collect();
        }
        self.pending.iter().map(|g| self.phenotype(g)).collect()
    }

    /// Updates the distribution with the values of the asked population (lower is better).
    pub fn tell(&mut self, values: &[f64]) -> Result<(), CmaError> {
        if self.pending.len() != self.lambda {
            return Err(CmaError::BadInput(
                "tell without a matching ask: ask for a population first".into(),
            ));
        }
        if values.len() != self.lambda {
            return Err(CmaError::BadInput(format!(
                "tell got {} values for a population of {}",
                values.len(),
                self.lambda
            )));
        }
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| v.is_nan()) {
            return Err(CmaError::BadInput(format!(
                "value {i} is {v}; expected a number"
            )));
        }
        let n = self.n;
        let mut order: Vec<usize> = (0..self.lambda).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
        let best = order[0];
        if self.best.as_ref().is_none_or(|(_, f)| values[best] < *f) {
            self.best = Some((self.phenotype(&self.pending[best]), values[best]));
        }
        let old = self.mean.clone();
        let ys: Vec<Vec<f64>> = order[..self.mu]
            .iter()
            .map(|&k| {
                self.pending[k]
                    .iter()
                    .zip(&old)
                    .map(|(x, m)| (x - m) / self.sigma)
                    .collect()
            })
            .collect();
        let yw: Vec<f64> = (0..n)
            .map(|i| {
                ys.iter()
                    .zip(&self.weights)
                    .map(|(y, w)| w * y[i])
                    .sum::<f64>()
            })
            .collect();
        for i in 0..n {
            self.mean[i] = old[i] + self.sigma * yw[i];
        }
        // C^{-1/2} y_w = B D^{-1} Bᵀ y_w.
        let (b, d) = self.eigen();
        let before = self.lra.is_some().then(|| Before {
            mean: old.clone(),
            sigma: self.sigma,
            cov: self.cov.clone(),
            inv_sqrt_cov: inv_sqrt(&b, &d, n),
        });
        let bt_y: Vec<f64> = (0..n)
            .map(|k| (0..n).map(|i| b[i * n + k] * yw[i]).sum::<f64>())
            .collect();
        let inv_sqrt_y: Vec<f64> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|k| b[i * n + k] * bt_y[k] / d[k].max(1e-300))
                    .sum::<f64>()
            })
            .collect();
        let csn = (self.cs * (2.0 - self.cs) * self.mueff).sqrt();
        for (p, y) in self.ps.iter_mut().zip(&inv_sqrt_y) {
            *p = (1.0 - self.cs) * *p + csn * y;
        }
        let ps_norm = norm(&self.ps);
        let gen1 = (self.generation + 1) as f64;
        let hsig = ps_norm / (1.0 - (1.0 - self.cs).powf(2.0 * gen1)).sqrt() / self.chi_n
            < 1.4 + 2.0 / (n as f64 + 1.0);
        let ccn = (self.cc * (2.0 - self.cc) * self.mueff).sqrt();
        let h = if hsig { 1.0 } else { 0.0 };
        for (p, y) in self.pc.iter_mut().zip(&yw) {
            *p = (1.0 - self.cc) * *p + h * ccn * y;
        }
        let c1a = self.c1 * (1.0 - (1.0 - h * h) * self.cc * (2.0 - self.cc));
        let decay = 1.0 - c1a - self.cmu;
        for i in 0..n {
            for j in 0..n {
                let rank_mu: f64 = ys
                    .iter()
                    .zip(&self.weights)
                    .map(|(y, w)| w * y[i] * y[j])
                    .sum();
                self.cov[i * n + j] = decay * self.cov[i * n + j]
                    + self.c1 * self.pc[i] * self.pc[j]
                    + self.cmu * rank_mu;
            }
        }
        // Keep C exactly symmetric.
        for i in 0..n {
            for j in i + 1..n {
                let s = 0.5 * (self.cov[i * n + j] + self.cov[j * n + i]);
                self.cov[i * n + j] = s;
                self.cov[j * n + i] = s;
            }
        }
        let exponent = ((self.cs / self.damps) * (ps_norm / self.chi_n - 1.0)).min(1.0);
        self.sigma *= exponent.exp();
        if let (Some(lra), Some(before)) = (self.lra.as_mut(), before) {
            lra.apply(&before, &mut self.mean, &mut self.sigma, &mut self.cov);
        }
        if let Some(bounds) = &self.bounds {
            bounds.principal(&mut self.mean);
        }
        let mut sorted: Vec<f64> = order.iter().map(|&k| values[k]).collect();
        sorted.truncate(self.lambda);
        self.last_values = sorted;
        self.best_history.push(values[best]);
        let keep = self.history_length();
        if self.best_history.len() > keep {
            let drop = self.best_history.len() - keep;
            self.best_history.drain(..drop);
        }
        self.pending.clear();
        self.generation += 1;
        self.evaluations += self.lambda as u64;
        Ok(())
    }

    /// `10 + ⌈30 n / λ⌉` generations, pycma's tolfun history.
    fn history_length(&self) -> usize {
        10 + (30 * self.n).div_ceil(self.lambda)
    }

    /// The iteration limit.
    pub fn maxiter(&self) -> u64 {
        if self.options.maxiter > 0 {
            self.options.maxiter
        } else {
            100 + (150.0 * ((self.n + 3) as f64).powi(2) / (self.lambda as f64).sqrt()) as u64
        }
    }

    /// Why the run should stop, if it should (checked after each tell).
    pub fn should_stop(&self) -> Option<StopReason> {
        if self.generation == 0 {
            return None;
        }
        let n = self.n;
        if self.generation >= self.maxiter() {
            return Some(StopReason::MaxIter);
        }
        let (b, d) = self.eigen();
        let max_std = (0..n)
            .map(|i| self.cov[i * n + i].max(0.0).sqrt().max(self.pc[i].abs()))
            .fold(0.0f64, f64::max);
        if self.sigma * max_std < self.options.tolx {
            return Some(StopReason::TolX);
        }
        let full = self.best_history.len() >= self.history_length();
        if full {
            let all = self.best_history.iter().chain(&self.last_values);
            let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
            if hi - lo < self.options.tolfun {
                return Some(StopReason::TolFun);
            }
            let (lo, hi) = self
                .best_history
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            if hi - lo < self.options.tolfunhist {
                return Some(StopReason::TolFunHist);
            }
        }
        let dmax = d.iter().fold(0.0f64, |a, &v| a.max(v));
        let dmin = d.iter().fold(f64::INFINITY, |a, &v| a.min(v));
        if dmin <= 0.0 || (dmax / dmin).powi(2) > self.options.tolconditioncov {
            return Some(StopReason::ConditionCov);
        }
        let axis = (self.generation as usize) % n;
        let moved = (0..n).any(|i| {
            let step = 0.1 * self.sigma * d[axis] * b[i * n + axis];
            self.mean[i] + step != self.mean[i]
        });
        if !moved {
            return Some(StopReason::NoEffectAxis);
        }
        if (0..n).any(|i| {
            let step = 0.2 * self.sigma * self.cov[i * n + i].max(0.0).sqrt();
            self.mean[i] + step == self.mean[i]
        }) {
            return Some(StopReason::NoEffectCoord);
        }
        if self.sigma * dmax > self.options.tolupsigma * self.sigma0 {
            return Some(StopReason::TolUpSigma);
        }
        None
    }
}

/// C^{-1/2} = B D^{-1} Bᵀ of C = B diag(D²) Bᵀ, row-major n × n.
fn inv_sqrt(b: &[f64], d: &[f64], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = (0..n)
                .map(|k| b[i * n + k] * b[j * n + k] / d[k].max(1e-300))
                .sum();
        }
    }
    out
}

/// IPOP-CMA-ES: CMA-ES restarted with a doubled population each time a run stops (Auger &
/// Hansen 2005). A restart starts from a point drawn uniformly in the bounds (or from `x0` when
/// there are none) with the initial step size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ipop {
    /// The current run.
    pub cma: CmaEs,
    /// Restarts done.
    pub restarts: u64,
    /// The most restarts allowed.
    pub max_restarts: u64,
    /// Population of the first run.
    pub base_lambda: usize,
    /// Each restart multiplies the population by this (2 in IPOP).
    pub incpopsize: f64,
    /// The start point of the first run.
    pub x0: Vec<f64>,
    /// Evaluations of finished runs.
    pub past_evaluations: u64,
    /// Best phenotype and value over every run.
    pub best: Option<(Vec<f64>, f64)>,
    /// Why each finished run stopped.
    pub stops: Vec<StopReason>,
}

impl Ipop {
    /// IPOP around a first run built like [`CmaEs::new`]; at most `max_restarts` restarts.
    pub fn new(
        x0: &[f64],
        sigma0: f64,
        bounds: Option<Bounds>,
        options: CmaOptions,
        seed: u64,
        max_restarts: u64,
    ) -> Result<Self, CmaError> {
        let cma = CmaEs::new(x0, sigma0, bounds, options, seed)?;
        Ok(Self {
            base_lambda: cma.lambda,
            cma,
            restarts: 0,
            max_restarts,
            incpopsize: 2.0,
            x0: x0.to_vec(),
            past_evaluations: 0,
            best: None,
            stops: Vec::new(),
        })
    }

    /// The next population (see [`CmaEs::ask`]).
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        self.cma.ask()
    }

    /// Tells the values and restarts the run if it stopped and restarts remain. Returns the stop
    /// reason of a run that ended with this tell.
    pub fn tell(&mut self, values: &[f64]) -> Result<Option<StopReason>, CmaError> {
        self.cma.tell(values)?;
        let improved = match (&self.cma.best, &self.best) {
            (Some((_, f)), Some((_, b))) => f < b,
            (Some(_), None) => true,
            (None, _) => false,
        };
        if improved {
            self.best = self.cma.best.clone();
        }
        let Some(reason) = self.cma.should_stop() else {
            return Ok(None);
        };
        if self.restarts < self.max_restarts {
            self.restart(reason)?;
        }
        Ok(Some(reason))
    }

    /// Whether the last run stopped and no restart is left.
    pub fn finished(&self) -> bool {
        self.restarts >= self.max_restarts && self.cma.should_stop().is_some()
    }

    fn restart(&mut self, reason: StopReason) -> Result<(), CmaError> {
        self.stops.push(reason);
        self.past_evaluations += self.cma.evaluations;
        self.restarts += 1;
        let lambda =
            (self.base_lambda as f64 * self.incpopsize.powi(self.restarts as i32)).round() as usize;
        let x0 = match &self.cma.bounds {
            Some(b) => {
                let mut rng = Stream::from_seed(stream_seed(
                    self.cma.seed,
                    self.restarts,
                    Purpose::Restart,
                    0,
                    0,
                ));
                b.lo.iter()
                    .zip(&b.hi)
                    .map(|(&lo, &hi)| rng.uniform(lo, hi))
                    .collect()
            }
            None => self.x0.clone(),
        };
        let options = CmaOptions {
            popsize: lambda,
            ..self.cma.options.clone()
        };
        self.cma = CmaEs::with_restart(
            &x0,
            self.cma.sigma0,
            self.cma.bounds.clone(),
            options,
            self.cma.seed,
            self.restarts,
        )?;
        Ok(())
    }

    /// Evaluations over every run.
    pub fn evaluations(&self) -> u64 {
        self.past_evaluations + self.cma.evaluations
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirroring_reflects_into_the_box() {
        let b = Bounds::unit(1);
        assert_eq!(b.mirror(&[0.25]), vec![0.25]);
        assert!((b.mirror(&[1.25])[0] - 0.75).abs() < 1e-15);
        assert!((b.mirror(&[-0.25])[0] - 0.25).abs() < 1e-15);
        assert!((b.mirror(&[2.25])[0] - 0.25).abs() < 1e-15);
        let mut x = [5.3];
        b.principal(&mut x);
        assert!((b.mirror(&x)[0] - b.mirror(&[5.3])[0]).abs() < 1e-12);
        assert!((-1.0..2.0).contains(&x[0]));
    }

    #[test]
    fn default_population_is_pycmas() {
        let c = CmaEs::new(&[0.0; 10], 1.0, None, CmaOptions::default(), 0).unwrap();
        assert_eq!((c.lambda, c.mu), (10, 5));
        let c = CmaEs::new(&[0.0; 5], 1.0, None, CmaOptions::default(), 0).unwrap();
        assert_eq!(c.lambda, 8);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(CmaEs::new(&[], 1.0, None, CmaOptions::default(), 0).is_err());
        assert!(CmaEs::new(&[0.0], 0.0, None, CmaOptions::default(), 0).is_err());
        let inverted = Bounds {
            lo: vec![1.0],
            hi: vec![0.0],
        };
        assert!(CmaEs::new(&[0.0], 1.0, Some(inverted), CmaOptions::default(), 0).is_err());
        let mut c = CmaEs::new(&[0.0], 1.0, None, CmaOptions::default(), 0).unwrap();
        assert!(c.tell(&[1.0; 4]).is_err(), "tell before ask");
        let pop = c.ask();
        assert!(c.tell(&vec![f64::NAN; pop.len()]).is_err());
    }
}
