//! The labelled training set and cross-validation.

use super::bayes::{GaussianNb, NbParams};
use super::features::{element_features, FeatureParams, Features};
use super::{Class, CLASS_NAMES, FEATURE_NAMES};
use crate::foundation::error::Result;
use crate::foundation::mesh::{prepare_element, HygieneParams};
use crate::foundation::shapes::families::{generate, ParamRange, ShapeClass, FAMILIES};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One labelled sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Its class.
    pub class: Class,
    /// The family that generated it.
    pub family: String,
    /// Its features.
    pub features: Features,
}

/// Settings of the training set.
#[derive(Debug, Clone, Copy)]
pub struct TrainingSetParams {
    /// RNG seed.
    pub seed: u64,
    /// Elements per class.
    pub per_class: usize,
    /// Which parameter ranges the families draw from.
    pub range: ParamRange,
}

impl Default for TrainingSetParams {
    fn default() -> Self {
        TrainingSetParams { seed: 2022, per_class: 200, range: ParamRange::Training }
    }
}

fn class_of(c: ShapeClass) -> Class {
    match c {
        ShapeClass::Standard => Class::Standard,
        ShapeClass::Combinatorial => Class::Combinatorial,
        ShapeClass::Custom => Class::Custom,
    }
}

/// Generates the labelled set: `per_class` elements per class, families in
/// turn, each randomly sized, tessellated and rotated; then its features.
/// Meshes are drawn in sequence from one seeded RNG, features in parallel,
/// so the set is the same for any number of threads.
pub fn training_set(params: &TrainingSetParams, features: &FeatureParams) -> Result<Vec<Sample>> {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut generated = Vec::new();
    for (class, families) in FAMILIES {
        for i in 0..params.per_class {
            let family = families[i % families.len()];
            generated.push(generate(class, family, &mut rng, params.range)?);
        }
    }
    generated
        .into_par_iter()
        .enumerate()
        .map(|(i, g)| {
            let name = format!("{}_{i}", g.family);
            let element = prepare_element(&name, g.mesh, &HygieneParams::default()).map_err(|d| {
                crate::Error::InvalidElements { path: "generated training set".into(), elements: vec![d] }
            })?;
            let (f, _) = element_features(element.mesh(), features, &name)?;
            Ok(Sample { class: class_of(g.class), family: g.family.to_string(), features: f })
        })
        .collect()
}

/// Fits the classifier to samples.
pub fn fit(samples: &[Sample], params: &NbParams) -> GaussianNb {
    let x: Vec<Vec<f64>> = samples.iter().map(|s| super::model_input(&s.features).to_vec()).collect();
    let y: Vec<usize> = samples.iter().map(|s| s.class as usize).collect();
    GaussianNb::fit(&CLASS_NAMES, &FEATURE_NAMES, &x, &y, params)
}

/// Accuracy and confusion matrix (`[true][predicted]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Fraction classified right.
    pub accuracy: f64,
    /// Counts, rows = true class, columns = predicted class.
    pub confusion: [[usize; 3]; 3],
}

/// Evaluates a model on samples.
pub fn evaluate(model: &GaussianNb, samples: &[Sample]) -> Evaluation {
    let mut confusion = [[0usize; 3]; 3];
    for s in samples {
        let predicted = model.predict(&super::model_input(&s.features));
        confusion[s.class as usize][predicted] += 1;
    }
    let right: usize = (0..3).map(|i| confusion[i][i]).sum();
    Evaluation { accuracy: right as f64 / samples.len().max(1) as f64, confusion }
}

/// k-fold (not stratified) cross-validation with a seeded shuffle.
pub fn cross_validate(samples: &[Sample], k: usize, seed: u64, params: &NbParams) -> Evaluation {
    let mut order: Vec<usize> = (0..samples.len()).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let mut fold_of = vec![0; samples.len()];
    for (rank, &i) in order.iter().enumerate() {
        fold_of[i] = rank % k;
    }
    let mut confusion = [[0usize; 3]; 3];
    for fold in 0..k {
        let pick = |in_fold: bool| -> Vec<Sample> {
            samples.iter().zip(&fold_of).filter(|(_, &f)| (f == fold) == in_fold).map(|(s, _)| s.clone()).collect()
        };
        let (test_set, train_set) = (pick(true), pick(false));
        let e = evaluate(&fit(&train_set, params), &test_set);
        for (row, add) in confusion.iter_mut().zip(e.confusion) {
            row.iter_mut().zip(add).for_each(|(c, a)| *c += a);
        }
    }
    let right: usize = (0..3).map(|i| confusion[i][i]).sum();
    Evaluation { accuracy: right as f64 / samples.len().max(1) as f64, confusion }
}

/// How `swarmcast train` makes the shipped classifier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainParams {
    /// Seed of the training set (and of the folds).
    pub seed: u64,
    /// Generated elements per class.
    pub per_class: usize,
    /// Folds of the cross-validation (at least 2, at most half of `per_class`).
    pub folds: usize,
    /// Seed of the hold-out set (half as many, unseen parameter ranges).
    pub holdout_seed: u64,
}

/// A trained classifier with its evaluation.
pub struct Trained {
    /// The classifier file (model, training figures, samples).
    pub file: super::ModelFile,
    /// The cross-validation.
    pub cross_validation: Evaluation,
    /// The hold-out evaluation.
    pub holdout: Evaluation,
    /// The hold-out samples.
    pub holdout_samples: Vec<Sample>,
}

/// Generates the training set, cross-validates, fits and evaluates on a
/// hold-out set: the classifier `swarmcast train` writes.
pub fn train(params: &TrainParams) -> Result<Trained> {
    let features = FeatureParams::default();
    let set = TrainingSetParams { seed: params.seed, per_class: params.per_class, range: ParamRange::Training };
    let samples = training_set(&set, &features)?;
    let nb = NbParams::default();
    let cross_validation = cross_validate(&samples, params.folds, params.seed, &nb);
    let model = fit(&samples, &nb);
    let holdout_set =
        TrainingSetParams { seed: params.holdout_seed, per_class: params.per_class / 2, range: ParamRange::Holdout };
    let holdout_samples = training_set(&holdout_set, &features)?;
    let holdout = evaluate(&model, &holdout_samples);
    let training = super::TrainingInfo {
        seed: params.seed,
        samples: samples.len(),
        folds: params.folds,
        cv_accuracy: cross_validation.accuracy,
        cv_confusion: cross_validation.confusion,
        holdout_seed: params.holdout_seed,
        holdout_samples: holdout_samples.len(),
        holdout_accuracy: holdout.accuracy,
    };
    Ok(Trained { file: super::ModelFile { model, training, samples }, cross_validation, holdout, holdout_samples })
}
