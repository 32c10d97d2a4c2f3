//! Gaussian Naive Bayes over the feature vector.
//!
//! Fitting keeps, per class, the prior (class frequency), and per feature the
//! mean and variance; every variance is raised by a floor of
//! `var_smoothing × the largest feature variance` (scikit-learn's rule) so a
//! feature that is constant within a class cannot produce an infinite
//! density. Prediction works in log space: `log p(c) + Σ_j log N(x_j; μ_cj,
//! σ²_cj)`, normalised with log-sum-exp.

use serde::{Deserialize, Serialize};

/// A fitted Gaussian Naive Bayes model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaussianNb {
    /// Class names, in the order of the other fields.
    pub classes: Vec<String>,
    /// Feature names.
    pub features: Vec<String>,
    /// log p(class).
    pub log_prior: Vec<f64>,
    /// Mean per class and feature.
    pub mean: Vec<Vec<f64>>,
    /// Variance per class and feature, floor included.
    pub variance: Vec<Vec<f64>>,
    /// The variance floor that was added.
    pub variance_floor: f64,
}

/// Fitting options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NbParams {
    /// Variance floor as a fraction of the largest feature variance.
    pub var_smoothing: f64,
}

impl Default for NbParams {
    fn default() -> Self {
        NbParams { var_smoothing: 1e-9 }
    }
}

impl GaussianNb {
    /// Fits to samples `x` (one row per sample) with class indices `y`.
    /// Every class must have at least one sample.
    pub fn fit(classes: &[&str], features: &[&str], x: &[Vec<f64>], y: &[usize], params: &NbParams) -> GaussianNb {
        let (d, n) = (features.len(), x.len());
        assert!(n == y.len() && n > 0 && x.iter().all(|r| r.len() == d));
        let variance_of = |rows: &[&Vec<f64>], j: usize| {
            let m = rows.iter().map(|r| r[j]).sum::<f64>() / rows.len() as f64;
            (m, rows.iter().map(|r| (r[j] - m).powi(2)).sum::<f64>() / rows.len() as f64)
        };
        let all: Vec<&Vec<f64>> = x.iter().collect();
        let largest = (0..d).map(|j| variance_of(&all, j).1).fold(0.0, f64::max);
        let variance_floor = params.var_smoothing * largest;
        let (mut log_prior, mut mean, mut variance) = (Vec::new(), Vec::new(), Vec::new());
        for (c, name) in classes.iter().enumerate() {
            let rows: Vec<&Vec<f64>> = x.iter().zip(y).filter(|(_, &yc)| yc == c).map(|(r, _)| r).collect();
            assert!(!rows.is_empty(), "class '{name}' has no samples");
            log_prior.push((rows.len() as f64 / n as f64).ln());
            let stats: Vec<(f64, f64)> = (0..d).map(|j| variance_of(&rows, j)).collect();
            mean.push(stats.iter().map(|s| s.0).collect());
            variance.push(stats.iter().map(|s| s.1 + variance_floor).collect());
        }
        GaussianNb {
            classes: classes.iter().map(|s| s.to_string()).collect(),
            features: features.iter().map(|s| s.to_string()).collect(),
            log_prior,
            mean,
            variance,
            variance_floor,
        }
    }

    /// Joint log-likelihood `log p(c) + log p(x | c)` per class, using only
    /// the features in `use_features` (all: `0..d`).
    pub fn joint_log_likelihood(&self, x: &[f64], use_features: &[usize]) -> Vec<f64> {
        (0..self.classes.len())
            .map(|c| {
                self.log_prior[c]
                    + use_features
                        .iter()
                        .map(|&j| {
                            let v = self.variance[c][j];
                            -0.5 * (std::f64::consts::TAU * v).ln() - (x[j] - self.mean[c][j]).powi(2) / (2.0 * v)
                        })
                        .sum::<f64>()
            })
            .collect()
    }

    /// Class probabilities for one sample (in class order).
    pub fn predict_proba(&self, x: &[f64]) -> Vec<f64> {
        let all: Vec<usize> = (0..self.features.len()).collect();
        normalise(&self.joint_log_likelihood(x, &all))
    }

    /// The most probable class index.
    pub fn predict(&self, x: &[f64]) -> usize {
        argmax(&self.predict_proba(x))
    }
}

/// Probabilities from log-likelihoods by log-sum-exp.
pub(crate) fn normalise(jll: &[f64]) -> Vec<f64> {
    let max = jll.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let log_sum = max + jll.iter().map(|v| (v - max).exp()).sum::<f64>().ln();
    jll.iter().map(|v| (v - log_sum).exp()).collect()
}

pub(crate) fn argmax(values: &[f64]) -> usize {
    (0..values.len()).max_by(|&a, &b| values[a].total_cmp(&values[b]).then(b.cmp(&a))).unwrap_or(0)
}
