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

use crate::foundation::error::{ClassifierProblem, Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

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

impl ModelFile {
    /// Reads a model file's JSON `text` and [validates](ModelFile::validate)
    /// it; errors name `path` and the field (serde's message names a
    /// missing or mistyped one, with its line).
    pub fn from_json(path: &Path, text: &str) -> Result<ModelFile> {
        let fail = |problem| Error::Classifier { path: path.into(), problem };
        let file: ModelFile =
            serde_json::from_str(text).map_err(|e| fail(ClassifierProblem::Shape { detail: e.to_string() }))?;
        file.validate().map_err(fail)?;
        Ok(file)
    }

    /// Checks what serde cannot: the classes and features are this
    /// version's ([`CLASS_NAMES`], [`FEATURE_NAMES`], in order), every array
    /// has one entry per class (and per feature), the numbers (the samples'
    /// features too) are finite and every variance is positive. The problem
    /// names the field, e.g. `model.mean[1]: 2 values, expected 3`.
    pub fn validate(&self) -> std::result::Result<(), ClassifierProblem> {
        let m = &self.model;
        let field =
            |field: String, found: String, expected: String| ClassifierProblem::Field { field, found, expected };
        let names = |field: &str, found: &[String], expected: &[&str]| {
            if found.iter().map(String::as_str).ne(expected.iter().copied()) {
                return Err(ClassifierProblem::Field {
                    field: format!("model.{field}"),
                    found: format!("{found:?}"),
                    expected: format!("{expected:?}"),
                });
            }
            Ok(())
        };
        names("classes", &m.classes, &CLASS_NAMES)?;
        names("features", &m.features, &FEATURE_NAMES)?;
        let length = |name: String, len: usize, n: usize| {
            if len != n {
                return Err(field(name, format!("{len} values"), n.to_string()));
            }
            Ok(())
        };
        let (classes, features) = (CLASS_NAMES.len(), FEATURE_NAMES.len());
        length("model.log_prior".into(), m.log_prior.len(), classes)?;
        length("model.mean".into(), m.mean.len(), classes)?;
        length("model.variance".into(), m.variance.len(), classes)?;
        for c in 0..classes {
            length(format!("model.mean[{c}]"), m.mean[c].len(), features)?;
            length(format!("model.variance[{c}]"), m.variance[c].len(), features)?;
        }
        if let Some(c) = m.log_prior.iter().position(|p| !(p.is_finite() && *p <= 0.0)) {
            let expected = "the logarithm of a probability (finite, at most 0)";
            return Err(field(format!("model.log_prior[{c}]"), m.log_prior[c].to_string(), expected.into()));
        }
        for c in 0..classes {
            for j in 0..features {
                if !m.mean[c][j].is_finite() {
                    return Err(field(
                        format!("model.mean[{c}][{j}]"),
                        m.mean[c][j].to_string(),
                        "a finite number".into(),
                    ));
                }
                let v = m.variance[c][j];
                if !(v > 0.0 && v.is_finite()) {
                    return Err(field(format!("model.variance[{c}][{j}]"), v.to_string(), "a positive number".into()));
                }
            }
        }
        if !(m.variance_floor >= 0.0 && m.variance_floor.is_finite()) {
            let found = m.variance_floor.to_string();
            return Err(field("model.variance_floor".into(), found, "a number of at least 0".into()));
        }
        for (i, sample) in self.samples.iter().enumerate() {
            for (value, name) in sample.features.to_array().into_iter().zip(FEATURE_NAMES) {
                if !value.is_finite() {
                    let name = format!("samples[{i}].features.{name}");
                    return Err(field(name, value.to_string(), "a finite number".into()));
                }
            }
        }
        Ok(())
    }
}

/// The model shipped inside the binary (`models/classifier.json`).
pub fn shipped_model() -> ModelFile {
    ModelFile::from_json(Path::new("models/classifier.json"), include_str!("../../../models/classifier.json"))
        .unwrap_or_else(|e| panic!("the shipped classifier is valid: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped_json() -> serde_json::Value {
        serde_json::from_str(include_str!("../../../models/classifier.json")).unwrap()
    }

    fn message(json: &serde_json::Value) -> String {
        ModelFile::from_json(Path::new("my/classifier.json"), &json.to_string()).unwrap_err().to_string()
    }

    #[test]
    fn the_shipped_model_is_valid() {
        assert!(shipped_model().validate().is_ok());
    }

    #[test]
    fn a_missing_field_is_named_with_the_file() {
        let mut json = shipped_json();
        json["model"].as_object_mut().unwrap().remove("variance");
        let e = message(&json);
        assert!(e.starts_with("my/classifier.json: not a swarmcast classifier"), "{e}");
        assert!(e.contains("missing field `variance`"), "{e}");
        assert!(message(&serde_json::json!({"not": 1})).contains("missing field `model`"));
    }

    #[test]
    fn mismatched_lengths_are_named_by_field() {
        let mut json = shipped_json();
        json["model"]["mean"][1].as_array_mut().unwrap().pop();
        assert_eq!(message(&json), "my/classifier.json: model.mean[1]: 2 values, expected 3");
        let mut json = shipped_json();
        json["model"]["log_prior"].as_array_mut().unwrap().push(serde_json::json!(-1.0));
        assert_eq!(message(&json), "my/classifier.json: model.log_prior: 4 values, expected 3");
        let mut json = shipped_json();
        json["model"]["variance"].as_array_mut().unwrap().pop();
        assert_eq!(message(&json), "my/classifier.json: model.variance: 2 values, expected 3");
    }

    #[test]
    fn wrong_names_and_values_are_named_by_field() {
        let mut json = shipped_json();
        json["model"]["classes"] = serde_json::json!(["custom", "combinatorial", "standard"]);
        assert!(message(&json).contains("model.classes: [\"custom\""), "{}", message(&json));
        let mut json = shipped_json();
        json["model"]["features"].as_array_mut().unwrap().pop();
        assert!(message(&json).starts_with("my/classifier.json: model.features: "), "{}", message(&json));
        let mut json = shipped_json();
        json["model"]["variance"][2][0] = serde_json::json!(0.0);
        assert_eq!(message(&json), "my/classifier.json: model.variance[2][0]: 0, expected a positive number");
        let mut json = shipped_json();
        json["model"]["variance_floor"] = serde_json::json!(-1.0);
        assert!(message(&json).contains("model.variance_floor: -1"), "{}", message(&json));
    }
}
