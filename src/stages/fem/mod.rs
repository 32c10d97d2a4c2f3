//! Deflection of the unsegmented element: linear elasticity on its voxels.
//!
//! **Input → output:** a [`Voxelization`], a [`Material`], supports and
//! loads ([`FemParams`]) → [`Problem`] (one trilinear hexahedron per voxel,
//! fixed dofs, nodal loads incl. self-weight) → [`Solution`] (displacement
//! per node) → a [`VoxelField`] per voxel: deflection magnitude, the value
//! mapped to −1 (least) … 1 (largest) that the agents use, and von Mises
//! stress. [`import`] reads an external result instead.
//!
//! Method: matrix-free conjugate gradients preconditioned by a geometric
//! multigrid V-cycle on the voxel hierarchy ([`multigrid`], [`solve`]);
//! every voxel shares one element stiffness scaled by the voxel size.
//!
//! Invariants: displacements are in world axes; supports fix world
//! components; the system is checked to be held (every connected part
//! supported against all six rigid motions) before it is solved, so an
//! unsupported element is an error, not a hang; results are identical at
//! any thread count.

// Element matrices are indexed by dof arithmetic (3·corner + component);
// index loops say that more plainly than iterator chains.
#![allow(clippy::needless_range_loop)]

pub mod field;
pub mod hex8;
pub mod import;
mod model;
mod multigrid;
mod solve;

pub use field::VoxelField;
pub use hex8::Material;
pub use solve::{Convergence, SolverParams};

use crate::foundation::error::{AnalysisProblem, Error, MemoryHint, Result};
use crate::foundation::memory;
use crate::stages::voxel::Voxelization;
use glam::{DVec3, IVec3};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A world axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// World x.
    X,
    /// World y.
    Y,
    /// World z (up).
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Where a support or an area load acts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Region {
    /// Nodes within `within` metres (default half a voxel) of the
    /// element's lowest point along `axis`.
    Lowest {
        /// The axis.
        axis: Axis,
        /// Depth of the region, metres.
        within: Option<f64>,
    },
    /// Nodes within `within` metres (default half a voxel) of the highest
    /// point along `axis`.
    Highest {
        /// The axis.
        axis: Axis,
        /// Depth of the region, metres.
        within: Option<f64>,
    },
    /// Nodes inside a world box, metres.
    Box {
        /// Lowest corner.
        min: DVec3,
        /// Highest corner.
        max: DVec3,
    },
}

impl fmt::Display for Region {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let within = |w: &Option<f64>| w.map(|w| format!(" within {w} m")).unwrap_or_default();
        match self {
            Region::Lowest { axis, within: w } => write!(f, "lowest along {axis:?}{}", within(w)),
            Region::Highest { axis, within: w } => write!(f, "highest along {axis:?}{}", within(w)),
            Region::Box { min, max } => {
                write!(f, "box ({:.3}, {:.3}, {:.3})…({:.3}, {:.3}, {:.3})", min.x, min.y, min.z, max.x, max.y, max.z)
            }
        }
    }
}

/// Which displacement components a support fixes, e.g. `"xyz"` or `"z"`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Components(pub String);

impl Components {
    fn mask(&self) -> u8 {
        self.0
            .chars()
            .map(|c| match c {
                'x' => 1,
                'y' => 2,
                'z' => 4,
                _ => 0,
            })
            .fold(0, |a, b| a | b)
    }
}

/// A support: nodes of a region with some displacement components fixed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Support {
    /// Where.
    pub region: Region,
    /// Fixed components, world axes: `"xyz"` clamps.
    pub fixed: Components,
}

impl std::str::FromStr for Support {
    type Err = String;
    /// `x-`, `x+`, `y-`, … `z+`: clamps the nodes of the lowest (−) or
    /// highest (+) layer along that world axis.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (axis, side) = parse_side(s)?;
        let region = if side { Region::Highest { axis, within: None } } else { Region::Lowest { axis, within: None } };
        Ok(Support { region, fixed: Components("xyz".into()) })
    }
}

fn parse_side(s: &str) -> std::result::Result<(Axis, bool), String> {
    let axis = match s.chars().next() {
        Some('x') => Axis::X,
        Some('y') => Axis::Y,
        Some('z') => Axis::Z,
        _ => return Err(format!("'{s}': expected x-, x+, y-, y+, z- or z+")),
    };
    match &s[1..] {
        "-" => Ok((axis, false)),
        "+" => Ok((axis, true)),
        _ => Err(format!("'{s}': expected x-, x+, y-, y+, z- or z+")),
    }
}

/// A load besides self-weight. Forces in newtons, world axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Load {
    /// A force at the node nearest `at`.
    Point {
        /// Where, metres.
        at: DVec3,
        /// Force, N.
        force: DVec3,
    },
    /// A force per metre along the segment `from`–`to`.
    Line {
        /// Start, metres.
        from: DVec3,
        /// End, metres.
        to: DVec3,
        /// Force per length, N/m.
        force_per_m: DVec3,
    },
    /// A traction (N/m²) on the element's surface in a region: for a
    /// lowest/highest region the faces facing out along that side, for a
    /// box the faces the traction presses on.
    Area {
        /// Where.
        region: Region,
        /// Force per area, N/m².
        traction: DVec3,
    },
}

impl std::str::FromStr for Load {
    type Err = String;
    /// `point:X,Y,Z:FX,FY,FZ` (N), `line:X1,Y1,Z1:X2,Y2,Z2:FX,FY,FZ`
    /// (N/m) or `area:z+:TX,TY,TZ` (N/m² on the top faces; any of x-…z+).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let parts: Vec<&str> = s.split(':').collect();
        let vec = |t: &str| -> std::result::Result<DVec3, String> {
            let v: Vec<f64> = t
                .split(',')
                .map(|x| x.trim().parse::<f64>().map_err(|_| format!("'{t}' in '{s}': not a number")))
                .collect::<std::result::Result<_, _>>()?;
            match v[..] {
                [x, y, z] if v.iter().all(|x| x.is_finite()) => Ok(DVec3::new(x, y, z)),
                _ => Err(format!("'{t}' in '{s}': expected three numbers x,y,z")),
            }
        };
        match parts[..] {
            ["point", at, f] => Ok(Load::Point { at: vec(at)?, force: vec(f)? }),
            ["line", a, b, f] => Ok(Load::Line { from: vec(a)?, to: vec(b)?, force_per_m: vec(f)? }),
            ["area", side, t] => {
                let (axis, high) = parse_side(side)?;
                let region =
                    if high { Region::Highest { axis, within: None } } else { Region::Lowest { axis, within: None } };
                Ok(Load::Area { region, traction: vec(t)? })
            }
            _ => Err(format!(
                "'{s}': expected point:X,Y,Z:FX,FY,FZ, line:X1,Y1,Z1:X2,Y2,Z2:FX,FY,FZ or area:z+:TX,TY,TZ"
            )),
        }
    }
}

/// Everything the analysis needs besides the voxels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FemParams {
    /// The material.
    pub material: Material,
    /// Gravitational acceleration, m/s², world axes.
    pub gravity: DVec3,
    /// Whether the element's own weight loads it.
    pub self_weight: bool,
    /// Supports (at least one).
    pub supports: Vec<Support>,
    /// Loads besides self-weight.
    pub loads: Vec<Load>,
    /// Solver settings.
    pub solver: SolverParams,
}

impl Default for FemParams {
    fn default() -> Self {
        FemParams {
            material: Material::default(),
            gravity: DVec3::new(0.0, 0.0, -9.81),
            self_weight: true,
            supports: Vec::new(),
            loads: Vec::new(),
            solver: SolverParams::default(),
        }
    }
}

/// The discretised system: nodes, hexahedra, fixed dofs and nodal loads.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Problem {
    /// Node lattice coordinates (voxel corners: voxel v has corners v + {0,1}³).
    pub node_coords: Vec<IVec3>,
    /// Node world positions, metres.
    pub nodes: Vec<DVec3>,
    /// The 8 nodes of each voxel (in the voxelization's order), corner
    /// `a = ax + 2·ay + 4·az` at offset (ax, ay, az) along the grid axes.
    pub elements: Vec<[u32; 8]>,
    /// Per node: bit c set when world component c is fixed.
    pub fixed: Vec<u8>,
    /// Nodal loads, N (3 per node, world axes), zero at fixed dofs.
    pub forces: Vec<f64>,
    /// Voxel edge, metres.
    pub voxel_size: f64,
}

impl Problem {
    /// The problem as the JSON input of the independent reference solver
    /// `tests/fem_reference.py` (scikit-fem): nodes, elements, material,
    /// fixed (node, component) pairs and nodal forces.
    pub fn reference_json(&self, material: &Material) -> String {
        let fixed: Vec<[usize; 2]> = self
            .fixed
            .iter()
            .enumerate()
            .flat_map(|(n, &f)| (0..3).filter(move |c| f >> c & 1 == 1).map(move |c| [n, c]))
            .collect();
        serde_json::json!({
            "nodes": self.nodes.iter().map(|x| x.to_array()).collect::<Vec<_>>(),
            "elements": self.elements,
            "youngs_modulus": material.youngs_modulus_pa,
            "poisson_ratio": material.poisson_ratio,
            "fixed": fixed,
            "forces": self.forces.chunks(3).collect::<Vec<_>>(),
        })
        .to_string()
    }
}

/// Displacements of a solved [`Problem`].
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Per node, metres, world axes.
    pub displacement: Vec<DVec3>,
    /// How the solver got there.
    pub convergence: Convergence,
}

/// Sets up the system for `voxels` of `element` (named in errors).
pub fn problem(voxels: &Voxelization, params: &FemParams, element: &str) -> Result<Problem> {
    if voxels.coords.is_empty() {
        return Err(Error::Analysis {
            element: element.into(),
            problem: AnalysisProblem::NoVoxels { voxel_size_m: voxels.frame.voxel_size },
        });
    }
    let level = multigrid::Level::with_elements(voxels.coords.clone());
    let nodes = model::Nodes::new(&level.nodes, &voxels.frame);
    let fixed = model::fixed_dofs(&nodes, &params.supports, element)?;
    model::check_supported(&nodes, &level.corners, &fixed, element)?;
    let mut forces = vec![0.0; 3 * level.nodes.len()];
    if params.self_weight {
        let w = params.gravity * (params.material.density_kg_m3 * voxels.frame.voxel_size.powi(3) / 8.0);
        for c in &level.corners {
            for &n in c {
                for k in 0..3 {
                    forces[3 * n as usize + k] += w[k];
                }
            }
        }
    }
    model::apply_loads(&nodes, &voxels.coords, &params.loads, &mut forces, element)?;
    for (n, &m) in fixed.iter().enumerate() {
        for c in 0..3 {
            if m >> c & 1 == 1 {
                forces[3 * n + c] = 0.0;
            }
        }
    }
    let positions = (0..level.nodes.len()).map(|n| nodes.position(n)).collect();
    Ok(Problem {
        node_coords: level.nodes.clone(),
        nodes: positions,
        elements: level.corners,
        fixed,
        forces,
        voxel_size: voxels.frame.voxel_size,
    })
}

/// Solves `problem` for the voxels it was set up from.
pub fn solve(voxels: &Voxelization, problem: &Problem, params: &FemParams, element: &str) -> Result<Solution> {
    let k = hex8::rotated(&hex8::stiffness(&params.material, voxels.frame.voxel_size), voxels.frame.rotation);
    assert_eq!(problem.elements.len(), voxels.coords.len(), "the problem was set up from these voxels");
    // The problem's own connectivity: no second pass over the voxels.
    let connectivity = multigrid::Level::with_connectivity(
        voxels.coords.clone(),
        problem.node_coords.clone(),
        problem.elements.clone(),
    );
    let finest = multigrid::Level::finest(connectivity, &k, &problem.fixed);
    let hierarchy = solve::Hierarchy::new(finest, &params.solver);
    if !hierarchy.is_definite() {
        return Err(Error::Analysis { element: element.into(), problem: AnalysisProblem::Singular });
    }
    let (u, convergence) = hierarchy.solve(&problem.forces, &params.solver);
    if !convergence.converged {
        return Err(Error::Analysis {
            element: element.into(),
            problem: AnalysisProblem::NotConverged {
                iterations: convergence.iterations,
                relative_residual: convergence.relative_residual,
                tolerance: params.solver.tolerance,
            },
        });
    }
    Ok(Solution { displacement: u.chunks_exact(3).map(|d| DVec3::new(d[0], d[1], d[2])).collect(), convergence })
}

/// Peak bytes of analysing `voxels` voxels: per element its corners, keys,
/// the smoother's scratch and its share of the hierarchy (about 290 B), per
/// node (about 1.5 per voxel) the vectors of the conjugate gradients, the
/// prolongations and the problem (about 580 B), and the coarsest level's
/// dense factor.
pub fn memory_estimate(voxels: usize) -> f64 {
    (290.0 + 1.5 * 580.0) * voxels as f64 + 12e6
}

/// Problem, solution and the per-voxel field in one call.
pub fn analyse(voxels: &Voxelization, params: &FemParams, element: &str) -> Result<(Problem, Solution, VoxelField)> {
    let estimate = memory_estimate(voxels.coords.len());
    let h = voxels.frame.voxel_size;
    let extent = voxels.dims.max_element() as f64 * h;
    let at_least_m = h * memory::excess(estimate).cbrt() * 1.01;
    memory::check("the deflection analysis", estimate, extent, MemoryHint::LargerVoxel { at_least_m })?;
    let p = problem(voxels, params, element)?;
    let s = solve(voxels, &p, params, element)?;
    let f = field::voxel_field(voxels, &p, &s, &params.material);
    Ok((p, s, f))
}
