//! The trilinear hexahedron: one cube-shaped voxel, 8 corner nodes, 24
//! degrees of freedom.
//!
//! Local corner `a = ax + 2·ay + 4·az` sits at `(ax, ay, az)` in the unit
//! cube; dof `3·a + c` is its displacement along axis `c`. Every voxel of a
//! grid shares one stiffness matrix: for a cube of side `h` it is `h` times
//! the unit cube's (strains scale as 1/h, the volume as h³).

use glam::{DMat3, DVec3};

/// A 24 × 24 element matrix, row-major.
pub type ElementMatrix = [f64; 576];

/// Isotropic linear elastic material.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio.
    pub poisson_ratio: f64,
    /// Density, kg/m³.
    pub density_kg_m3: f64,
}

impl Default for Material {
    /// Normal-strength concrete.
    fn default() -> Self {
        Material { youngs_modulus_pa: 30e9, poisson_ratio: 0.2, density_kg_m3: 2400.0 }
    }
}

impl Material {
    /// The 6 × 6 elasticity matrix in Voigt order (xx, yy, zz, yz, xz, xy;
    /// engineering shear strains).
    fn elasticity(&self) -> [[f64; 6]; 6] {
        let (e, nu) = (self.youngs_modulus_pa, self.poisson_ratio);
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = e / (2.0 * (1.0 + nu));
        let mut d = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = lambda;
            }
            d[i][i] = lambda + 2.0 * mu;
            d[i + 3][i + 3] = mu;
        }
        d
    }
}

/// Gradients of the 8 shape functions at `xi` in the unit cube.
fn shape_gradients(xi: DVec3) -> [DVec3; 8] {
    std::array::from_fn(|a| {
        let bit = |k: usize| (a >> k) & 1 == 1;
        let f = |k: usize| if bit(k) { xi[k] } else { 1.0 - xi[k] };
        let df = |k: usize| if bit(k) { 1.0 } else { -1.0 };
        DVec3::new(df(0) * f(1) * f(2), f(0) * df(1) * f(2), f(0) * f(1) * df(2))
    })
}

/// Strain-displacement matrix (6 × 24) at `xi` of the unit cube.
fn strain_matrix(xi: DVec3) -> [[f64; 24]; 6] {
    let g = shape_gradients(xi);
    let mut b = [[0.0; 24]; 6];
    for (a, g) in g.iter().enumerate() {
        let c = 3 * a;
        b[0][c] = g.x;
        b[1][c + 1] = g.y;
        b[2][c + 2] = g.z;
        b[3][c + 1] = g.z;
        b[3][c + 2] = g.y;
        b[4][c] = g.z;
        b[4][c + 2] = g.x;
        b[5][c] = g.y;
        b[5][c + 1] = g.x;
    }
    b
}

/// Stiffness of a cube of side `h` with edges along its frame's axes, in
/// that frame (2 × 2 × 2 Gauss points: exact for the trilinear element).
pub fn stiffness(material: &Material, h: f64) -> ElementMatrix {
    let d = material.elasticity();
    let g = 0.5 / 3f64.sqrt();
    let mut k = [0.0; 576];
    for q in 0..8 {
        let xi = DVec3::new(
            0.5 + if q & 1 == 1 { g } else { -g },
            0.5 + if q & 2 == 2 { g } else { -g },
            0.5 + if q & 4 == 4 { g } else { -g },
        );
        let b = strain_matrix(xi);
        // D·B, then Bᵀ·(D·B), weight 1/8 per point.
        let mut db = [[0.0; 24]; 6];
        for i in 0..6 {
            for j in 0..24 {
                db[i][j] = (0..6).map(|m| d[i][m] * b[m][j]).sum();
            }
        }
        for i in 0..24 {
            for j in 0..24 {
                k[24 * i + j] += 0.125 * h * (0..6).map(|m| b[m][i] * db[m][j]).sum::<f64>();
            }
        }
    }
    k
}

/// `k` expressed in world axes when the element's axes are the columns of
/// `rotation`: R·K·Rᵀ block by block.
pub fn rotated(k: &ElementMatrix, rotation: DMat3) -> ElementMatrix {
    let r = rotation.to_cols_array_2d(); // r[col][row]
    let rot = |row: usize, col: usize| r[col][row];
    let mut out = [0.0; 576];
    for a in 0..8 {
        for b in 0..8 {
            for i in 0..3 {
                for j in 0..3 {
                    let mut s = 0.0;
                    for m in 0..3 {
                        for n in 0..3 {
                            s += rot(i, m) * k[24 * (3 * a + m) + 3 * b + n] * rot(j, n);
                        }
                    }
                    out[24 * (3 * a + i) + 3 * b + j] = s;
                }
            }
        }
    }
    out
}

/// Von Mises stress at the centre of a cube of side `h` from its 24 corner
/// displacements (in the element's own axes).
pub fn von_mises(material: &Material, h: f64, u: &[f64; 24]) -> f64 {
    let b = strain_matrix(DVec3::splat(0.5));
    let d = material.elasticity();
    let strain: [f64; 6] = std::array::from_fn(|i| (0..24).map(|j| b[i][j] * u[j]).sum::<f64>() / h);
    let s: [f64; 6] = std::array::from_fn(|i| (0..6).map(|j| d[i][j] * strain[j]).sum());
    (0.5 * ((s[0] - s[1]).powi(2) + (s[1] - s[2]).powi(2) + (s[2] - s[0]).powi(2))
        + 3.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]))
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stiffness_is_symmetric_and_has_six_rigid_modes() {
        let k = stiffness(&Material::default(), 0.1);
        for i in 0..24 {
            for j in 0..24 {
                assert!((k[24 * i + j] - k[24 * j + i]).abs() <= 1e-6 * k[0].abs());
            }
        }
        // Translations and rotations cause no forces.
        let corner = |a: usize| DVec3::new((a & 1) as f64, ((a >> 1) & 1) as f64, ((a >> 2) & 1) as f64);
        let modes: Vec<Box<dyn Fn(DVec3) -> DVec3>> = vec![
            Box::new(|_| DVec3::X),
            Box::new(|_| DVec3::Y),
            Box::new(|_| DVec3::Z),
            Box::new(|p| DVec3::X.cross(p)),
            Box::new(|p| DVec3::Y.cross(p)),
            Box::new(|p| DVec3::Z.cross(p)),
        ];
        for mode in modes {
            let u: Vec<f64> = (0..8).flat_map(|a| mode(corner(a)).to_array()).collect();
            for i in 0..24 {
                let f: f64 = (0..24).map(|j| k[24 * i + j] * u[j]).sum();
                assert!(f.abs() <= 1e-6 * k[0], "rigid mode makes force {f}");
            }
        }
    }
}
