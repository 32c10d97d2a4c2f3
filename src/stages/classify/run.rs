//! Classifying every element of a model.

use super::{element_features, model_input, Class, FeatureParams, Features, GaussianNb};
use crate::foundation::mbb::OrientedBox;
use crate::foundation::mesh::Model;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Probability of each class.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClassProbabilities {
    /// P(standard).
    pub standard: f64,
    /// P(combinatorial).
    pub combinatorial: f64,
    /// P(custom).
    pub custom: f64,
}

/// The MBB as reported: centre, axes (one unit vector per row, longest
/// side first) and side lengths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MbbReport {
    /// Centre, metres.
    pub center: [f64; 3],
    /// Unit axes, longest side first.
    pub axes: [[f64; 3]; 3],
    /// Side lengths along the axes, metres.
    pub extents: [f64; 3],
}

impl From<&OrientedBox> for MbbReport {
    fn from(b: &OrientedBox) -> Self {
        MbbReport {
            center: b.center.to_array(),
            axes: [b.axes.x_axis.to_array(), b.axes.y_axis.to_array(), b.axes.z_axis.to_array()],
            extents: b.extents.to_array(),
        }
    }
}

/// The classification of one element.
#[derive(Debug, Clone, Serialize)]
pub struct ElementClass {
    /// Element name.
    pub name: String,
    /// Most probable class.
    pub class: Class,
    /// All three probabilities.
    pub probabilities: ClassProbabilities,
    /// The features it was classified by.
    pub features: Features,
    /// Its minimum bounding box.
    pub mbb: MbbReport,
    /// The full box, for later stages (its frame is the voxel frame).
    #[serde(skip)]
    pub oriented_box: OrientedBox,
}

/// Classifies one element's features.
pub fn classify_features(model: &GaussianNb, features: &Features) -> (Class, ClassProbabilities) {
    let p = model.predict_proba(&model_input(features));
    let class = Class::from_index(super::bayes::argmax(&p));
    (class, ClassProbabilities { standard: p[0], combinatorial: p[1], custom: p[2] })
}

/// Classifies every element (in parallel, results in element order). A
/// failure stays with its element.
pub fn classify_model(model: &Model, nb: &GaussianNb, params: &FeatureParams) -> Vec<crate::Result<ElementClass>> {
    model
        .elements
        .par_iter()
        .map(|e| {
            let (features, mbb) = element_features(e.mesh(), params, e.name())?;
            let (class, probabilities) = classify_features(nb, &features);
            Ok(ElementClass {
                name: e.name().to_string(),
                class,
                probabilities,
                features,
                mbb: (&mbb).into(),
                oriented_box: mbb,
            })
        })
        .collect()
}
