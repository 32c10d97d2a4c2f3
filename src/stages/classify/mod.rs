//! Element classification: standard, combinatorial or custom production.
//!
//! **Input → output:** a closed element mesh → its minimum bounding box
//! ([`crate::foundation::mbb`]), three scale-invariant features ([`features`]), and class
//! probabilities from a Gaussian Naive Bayes model ([`bayes`]) trained on a
//! generated, labelled set of parametric elements ([`training`]).
//!
//! Invariants: features do not depend on where or how the element is
//! rotated, nor (beyond 2 %) on how finely it is tessellated; the shipped
//! model ([`shipped_model`]) is the one `swarmcast train` writes to
//! `models/classifier.json`.

pub mod bayes;
pub mod features;
pub mod plot;
mod run;
pub mod training;

pub use bayes::GaussianNb;
pub use features::{element_features, FeatureParams, Features};
pub use run::{classify_features, classify_model, ClassProbabilities, ElementClass, MbbReport};

use serde::{Deserialize, Serialize};

/// Production class of an element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Class {
    /// Planar shuttering tables, hollow-core, standard cylinders.
    Standard = 0,
    /// One or more sides from printed formwork.
    Combinatorial = 1,
    /// Fully printed formwork.
    Custom = 2,
}

/// Class names in model order.
pub const CLASS_NAMES: [&str; 3] = ["standard", "combinatorial", "custom"];
/// Feature names in model order.
pub const FEATURE_NAMES: [&str; 3] = ["volume_ratio", "normal_deviation", "contour_deviation"];

impl Class {
    /// From a model class index.
    pub fn from_index(i: usize) -> Class {
        [Class::Standard, Class::Combinatorial, Class::Custom][i]
    }
    /// The lowercase name.
    pub fn name(self) -> &'static str {
        CLASS_NAMES[self as usize]
    }
}

/// What the classifier sees: (a), (b) and log10 of (c) + 1e-4. (c) spans
/// orders of magnitude near zero; its logarithm is close to normal within a
/// class, which Naive Bayes assumes.
pub fn model_input(f: &Features) -> [f64; 3] {
    [f.volume_ratio, f.normal_deviation, (f.contour_deviation + 1e-4).log10()]
}

/// A model file: the fitted model and how it was trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// The classifier; its inputs are [`model_input`] of the features.
    pub model: GaussianNb,
    /// Provenance and measured quality.
    pub training: TrainingInfo,
    /// The training samples (for plots of the feature space).
    pub samples: Vec<training::Sample>,
}

/// How a model was trained and how well it did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingInfo {
    /// Seed of the training set.
    pub seed: u64,
    /// Number of training elements.
    pub samples: usize,
    /// Folds of the cross-validation.
    pub folds: usize,
    /// Cross-validated accuracy.
    pub cv_accuracy: f64,
    /// Cross-validated confusion matrix, `[true][predicted]`.
    pub cv_confusion: [[usize; 3]; 3],
    /// Seed of the hold-out set (other parameter ranges).
    pub holdout_seed: u64,
    /// Number of hold-out elements.
    pub holdout_samples: usize,
    /// Accuracy on the hold-out set.
    pub holdout_accuracy: f64,
}

/// The model shipped inside the binary (`models/classifier.json`).
pub fn shipped_model() -> ModelFile {
    serde_json::from_str(include_str!("../../../models/classifier.json")).expect("models/classifier.json is valid")
}
