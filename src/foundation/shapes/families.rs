//! Randomised parametric element families for the classifier's training
//! set: standard, combinatorial and custom elements with realistic sizes
//! (0.2 m to 12 m), random tessellation density and variety inside each class.
//!
//! Each family draws its parameters from one of two disjoint-ish ranges:
//! [`ParamRange::Training`] and [`ParamRange::Holdout`], so a second set can
//! test the classifier on shape parameters it never saw.

use super::build::{box_mesh, circle, loft, prism, star_body, thickened_patch};
use crate::foundation::error::Result;
use crate::foundation::mesh::Mesh;
use crate::foundation::solid::Solid;
use glam::{DAffine3, DQuat, DVec2, DVec3};
use rand::Rng;
use std::f64::consts::{PI, TAU};

/// Which parameter ranges a family draws from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamRange {
    /// The ranges the shipped model is trained on.
    Training,
    /// Other ranges, for testing generalisation.
    Holdout,
}

/// Production class of a generated element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ShapeClass {
    /// Planar shuttering, hollow-core, standard cylinders.
    Standard,
    /// Some sides printed.
    Combinatorial,
    /// Fully printed.
    Custom,
}

/// A generated element: its class, family name and mesh (randomly placed).
pub struct Generated {
    /// Its class.
    pub class: ShapeClass,
    /// Family that made it.
    pub family: &'static str,
    /// The mesh, metres, randomly rotated and moved.
    pub mesh: Mesh,
}

struct Draw<'a, R: Rng> {
    rng: &'a mut R,
    range: ParamRange,
}

impl<R: Rng> Draw<'_, R> {
    /// Uniform in `train` or `holdout` depending on the range.
    fn pick(&mut self, train: (f64, f64), holdout: (f64, f64)) -> f64 {
        let (lo, hi) = if self.range == ParamRange::Training { train } else { holdout };
        self.rng.random_range(lo..=hi)
    }
    fn int(&mut self, train: (usize, usize), holdout: (usize, usize)) -> usize {
        let (lo, hi) = if self.range == ParamRange::Training { train } else { holdout };
        self.rng.random_range(lo..=hi)
    }
    fn unit(&mut self) -> f64 {
        self.rng.random_range(0.0..1.0)
    }
    /// A length in metres, log-uniform between the bounds.
    fn length(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + self.unit() * (hi.ln() - lo.ln())).exp()
    }
}

/// Names of all families, per class.
pub const FAMILIES: [(ShapeClass, &[&str]); 3] = [
    (ShapeClass::Standard, &["slab_or_wall", "polygonal_prism", "round_column", "hollow_core", "i_beam"]),
    (ShapeClass::Combinatorial, &["sculpted_sides", "curved_soffit", "tapered"]),
    (ShapeClass::Custom, &["twisted", "shell", "branching", "blob"]),
];

/// `count` elements that no parameter was tuned on: the printed families
/// in turn, from their holdout ranges, drawn from `seed`, named
/// `<family>_<seed>_<i>` (what the sweeps and `examples/generated` use).
pub fn holdout_elements(seed: u64, count: usize) -> Result<Vec<(String, Mesh)>> {
    use rand::SeedableRng;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let printed: Vec<(ShapeClass, &'static str)> = FAMILIES
        .iter()
        .filter(|(class, _)| *class != ShapeClass::Standard)
        .flat_map(|(class, names)| names.iter().map(move |n| (*class, *n)))
        .collect();
    (0..count)
        .map(|i| {
            let (class, family) = printed[i % printed.len()];
            let g = generate(class, family, &mut rng, ParamRange::Holdout)?;
            Ok((format!("{family}_{seed}_{i:02}"), g.mesh))
        })
        .collect()
}

/// A building's worth of elements that no parameter was tuned on:
/// `standard` elements of the standard families and `printed` of the
/// printed ones, from their holdout ranges, drawn from `seed`, the printed
/// ones spread evenly among the standard ones, named
/// `<family>_<seed>_<i>` (what the shard tests and `examples/building`
/// use).
pub fn building_elements(seed: u64, standard: usize, printed: usize) -> Result<Vec<(String, Mesh)>> {
    use rand::SeedableRng;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let of = |class: ShapeClass| -> Vec<(ShapeClass, &'static str)> {
        FAMILIES
            .iter()
            .filter(|(c, _)| (*c == ShapeClass::Standard) == (class == ShapeClass::Standard))
            .flat_map(|(c, names)| names.iter().map(move |n| (*c, *n)))
            .collect()
    };
    let (standard_families, printed_families) = (of(ShapeClass::Standard), of(ShapeClass::Custom));
    let count = standard + printed;
    let (mut s, mut p) = (0, 0);
    (0..count)
        .map(|i| {
            // Printed element k sits at about (k + ½) · count / printed.
            let printed_here = p < printed && (i + 1) * printed >= (2 * p + 1) * count / 2;
            let (class, family) = if printed_here || s == standard {
                p += 1;
                printed_families[(p - 1) % printed_families.len()]
            } else {
                s += 1;
                standard_families[(s - 1) % standard_families.len()]
            };
            let g = generate(class, family, &mut rng, ParamRange::Holdout)?;
            Ok((format!("{family}_{seed}_{i:03}"), g.mesh))
        })
        .collect()
}

/// One random element of family `family`, randomly rotated in space.
pub fn generate(class: ShapeClass, family: &'static str, rng: &mut impl Rng, range: ParamRange) -> Result<Generated> {
    let mut d = Draw { rng, range };
    let mesh = match family {
        "slab_or_wall" => slab_or_wall(&mut d),
        "polygonal_prism" => polygonal_prism(&mut d)?,
        "round_column" => round_column(&mut d)?,
        "hollow_core" => hollow_core(&mut d)?,
        "i_beam" => i_beam(&mut d)?,
        "sculpted_sides" => sculpted_sides(&mut d),
        "curved_soffit" => curved_soffit(&mut d),
        "tapered" => tapered(&mut d)?,
        "twisted" => twisted(&mut d)?,
        "shell" => shell(&mut d),
        "branching" => branching(&mut d)?,
        "blob" => blob(&mut d),
        other => panic!("unknown family {other}"),
    };
    let q = random_rotation(d.rng);
    let offset = DVec3::new(
        d.pick((-50.0, 50.0), (-500.0, 500.0)),
        d.pick((-50.0, 50.0), (-500.0, 500.0)),
        d.pick((0.0, 30.0), (0.0, 60.0)),
    );
    let mesh = mesh.map_positions(|p| q * p + offset);
    Ok(Generated { class, family, mesh })
}

/// A uniformly random rotation (Shoemake).
pub fn random_rotation(rng: &mut impl Rng) -> DQuat {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    DQuat::from_xyzw(a * (TAU * u2).sin(), a * (TAU * u2).cos(), b * (TAU * u3).sin(), b * (TAU * u3).cos()).normalize()
}

fn rect(w: f64, d: f64) -> Vec<DVec2> {
    let (x, y) = (w / 2.0, d / 2.0);
    vec![DVec2::new(-x, -y), DVec2::new(x, -y), DVec2::new(x, y), DVec2::new(-x, y)]
}

/// A box with each face split into an `n × n` grid of quads.
fn tessellated_box(size: DVec3, n: usize) -> Mesh {
    if n <= 1 {
        return box_mesh(-size / 2.0, size / 2.0);
    }
    // Rings around z with n points per side, n + 1 levels, flat caps fanned from the centre.
    let rings: Vec<Vec<DVec3>> = (0..=n)
        .map(|k| {
            let z = -size.z / 2.0 + size.z * k as f64 / n as f64;
            let corners = rect(size.x, size.y);
            (0..4)
                .flat_map(|s| {
                    let (a, b) = (corners[s], corners[(s + 1) % 4]);
                    (0..n).map(move |i| a.lerp(b, i as f64 / n as f64).extend(z))
                })
                .collect()
        })
        .collect();
    loft(&rings)
}

fn slab_or_wall(d: &mut Draw<impl Rng>) -> Mesh {
    let long = d.length(0.4, 12.0);
    let mid = long * d.pick((0.05, 1.0), (0.1, 0.9));
    let thin = (mid * d.pick((0.03, 1.0), (0.05, 0.8))).max(0.05);
    tessellated_box(DVec3::new(long, mid, thin), d.int((1, 6), (2, 10)))
}

fn polygonal_prism(d: &mut Draw<impl Rng>) -> Result<Mesh> {
    let n = d.int((3, 8), (5, 12));
    let r = d.length(0.1, 1.0);
    let h = d.length(0.3, 12.0);
    let mut section = circle(DVec2::ZERO, r, n);
    // Irregular but convex: stretch along one direction.
    let stretch = d.pick((1.0, 2.0), (1.0, 3.0));
    section.iter_mut().for_each(|p| p.x *= stretch);
    prism(&[section], -h / 2.0, h, d.int((0, 4), (0, 8)) as u32, 0.0, 1.0)
}

fn round_column(d: &mut Draw<impl Rng>) -> Result<Mesh> {
    let r = d.length(0.1, 0.8);
    let h = d.length(0.5, 12.0).max(2.5 * r);
    let segments = d.int((16, 96), (40, 160));
    prism(&[circle(DVec2::ZERO, r, segments)], -h / 2.0, h, d.int((0, 3), (0, 6)) as u32, 0.0, 1.0)
}

fn hollow_core(d: &mut Draw<impl Rng>) -> Result<Mesh> {
    let width = d.pick((0.6, 1.2), (0.9, 2.4));
    let depth = width * d.pick((0.12, 0.3), (0.1, 0.35));
    let length = d.length(2.0, 12.0);
    let voids = d.int((3, 8), (4, 12));
    let radius = depth * d.pick((0.25, 0.38), (0.2, 0.4)).min(0.45 * width / voids as f64 / depth);
    let segments = d.int((12, 32), (16, 48));
    let mut loops = vec![rect(width, depth)];
    for k in 0..voids {
        let x = -width / 2.0 + width * (k as f64 + 0.5) / voids as f64;
        let mut hole = circle(DVec2::new(x, 0.0), radius, segments);
        hole.reverse();
        loops.push(hole);
    }
    prism(&loops, -length / 2.0, length, 0, 0.0, 1.0)
}

fn i_beam(d: &mut Draw<impl Rng>) -> Result<Mesh> {
    let h = d.pick((0.3, 1.2), (0.2, 1.8));
    let b = h * d.pick((0.3, 0.8), (0.4, 1.0));
    let tf = h * d.pick((0.06, 0.15), (0.05, 0.2));
    let tw = b * d.pick((0.1, 0.3), (0.08, 0.35));
    let length = d.length(2.0, 12.0);
    let (x, y, w) = (b / 2.0, h / 2.0, tw / 2.0);
    let section = vec![
        DVec2::new(-x, -y),
        DVec2::new(x, -y),
        DVec2::new(x, -y + tf),
        DVec2::new(w, -y + tf),
        DVec2::new(w, y - tf),
        DVec2::new(x, y - tf),
        DVec2::new(x, y),
        DVec2::new(-x, y),
        DVec2::new(-x, y - tf),
        DVec2::new(-w, y - tf),
        DVec2::new(-w, -y + tf),
        DVec2::new(-x, -y + tf),
    ];
    prism(&[section], -length / 2.0, length, d.int((0, 2), (0, 6)) as u32, 0.0, 1.0)
}

/// A rectangular prism whose sides (1 to 3 of 4) bulge, ripple or carry a relief.
fn sculpted_sides(d: &mut Draw<impl Rng>) -> Mesh {
    let (w, dp) = (d.length(0.2, 4.0), d.length(0.15, 2.0));
    let h = d.length(0.5, 12.0).max(w.max(dp) * 0.5);
    let sides = d.int((1, 3), (1, 3));
    let first = d.int((0, 3), (0, 3));
    let amplitude = d.pick((0.04, 0.25), (0.02, 0.35)) * w.min(dp).max(0.1);
    let waves_s = d.pick((0.5, 3.0), (0.5, 5.0));
    let waves_z = d.pick((0.0, 3.0), (0.0, 5.0));
    let phase = d.unit() * TAU;
    let per_side = d.int((12, 40), (16, 60));
    let levels = d.int((12, 40), (16, 60));
    let corners = rect(w, dp);
    let rings: Vec<Vec<DVec3>> = (0..=levels)
        .map(|k| {
            let t = k as f64 / levels as f64;
            let z = -h / 2.0 + h * t;
            let mut ring = Vec::new();
            for s in 0..4 {
                let (a, b) = (corners[s], corners[(s + 1) % 4]);
                let sculpted = (s + 4 - first) % 4 < sides;
                let outward = (b - a).perp().normalize() * -1.0;
                let count = if sculpted { per_side } else { 1 };
                for i in 0..count {
                    let u = i as f64 / count as f64;
                    let mut p = a.lerp(b, u);
                    if sculpted {
                        let envelope = (PI * u).sin() * (PI * t).sin();
                        let ripple = 0.6 + 0.4 * (TAU * waves_s * u + TAU * waves_z * t + phase).sin();
                        p += outward * amplitude * envelope * ripple;
                    }
                    ring.push(p.extend(z));
                }
            }
            ring
        })
        .collect();
    loft(&rings)
}

/// A beam with a flat top and a curved soffit (fish-belly, arch or haunch).
fn curved_soffit(d: &mut Draw<impl Rng>) -> Mesh {
    let length = d.length(2.0, 12.0);
    let width = d.pick((0.2, 0.8), (0.15, 1.2));
    let end = length * d.pick((0.03, 0.08), (0.02, 0.1));
    let mid = end * d.pick((1.5, 3.0), (1.3, 4.0));
    let kind = d.int((0, 2), (0, 2));
    let levels = d.int((16, 64), (24, 96));
    let rings: Vec<Vec<DVec3>> = (0..=levels)
        .map(|k| {
            let x = length * k as f64 / levels as f64;
            let s = 2.0 * x / length - 1.0;
            let depth = match kind {
                0 => end + (mid - end) * (1.0 - s * s),   // fish belly
                1 => mid - (mid - end) * (1.0 - s * s),   // arch: deep at the supports
                _ => end + (mid - end) * s.abs().powi(3), // haunches
            };
            vec![
                DVec3::new(x, 0.0, -depth),
                DVec3::new(x, width, -depth),
                DVec3::new(x, width, 0.0),
                DVec3::new(x, 0.0, 0.0),
            ]
        })
        .collect();
    loft(&rings).map_positions(|p| p - DVec3::new(length / 2.0, width / 2.0, 0.0))
}

/// A prism tapering in one or both directions (planar, non-parallel sides).
fn tapered(d: &mut Draw<impl Rng>) -> Result<Mesh> {
    let (w, dp) = (d.length(0.2, 2.0), d.length(0.2, 1.5));
    let h = d.length(1.0, 12.0);
    let sx = d.pick((0.3, 0.8), (0.2, 0.9));
    let sy = if d.unit() < 0.5 { 1.0 } else { d.pick((0.4, 0.9), (0.3, 1.0)) };
    let solid = Solid::extrude(&[rect(w, dp)], h, d.int((0, 3), (0, 6)) as u32, 0.0, DVec2::new(sx, sy))?;
    Ok(solid.to_mesh()?.map_positions(|p| p - DVec3::Z * h / 2.0))
}

fn twisted(d: &mut Draw<impl Rng>) -> Result<Mesh> {
    let (w, dp) = (d.length(0.2, 1.5), d.length(0.15, 1.0));
    let h = d.length(1.0, 12.0);
    let section = if d.unit() < 0.6 { rect(w, dp) } else { circle(DVec2::ZERO, w / 2.0, d.int((3, 7), (4, 9))) };
    let twist = d.pick((45.0, 180.0), (30.0, 270.0));
    let scale = d.pick((0.4, 1.0), (0.3, 1.0));
    prism(&[section], -h / 2.0, h, d.int((20, 80), (30, 120)) as u32, twist, scale)
}

fn shell(d: &mut Draw<impl Rng>) -> Mesh {
    let (sx, sy) = (d.length(1.0, 10.0), d.length(1.0, 8.0));
    let rise = sx.min(sy) * d.pick((0.1, 0.4), (0.08, 0.5));
    let thickness = (sx.min(sy) * d.pick((0.02, 0.08), (0.015, 0.1))).max(0.04);
    let kind = d.int((0, 2), (0, 2));
    let wave = d.pick((1.0, 2.5), (1.5, 3.5));
    let (nu, nv) = (d.int((12, 48), (20, 64)), d.int((12, 48), (20, 64)));
    thickened_patch(
        move |u, v| {
            let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
            let z = match kind {
                0 => rise * (1.0 - 0.5 * (a * a + b * b)),                // dome
                1 => rise * 0.5 * (a * a - b * b),                        // saddle
                _ => rise * 0.5 * (PI * wave * a).sin() * (PI * b).cos(), // wave
            };
            DVec3::new(sx * (u - 0.5), sy * (v - 0.5), z)
        },
        nu,
        nv,
        thickness,
    )
}

fn branching(d: &mut Draw<impl Rng>) -> Result<Mesh> {
    let scale = d.length(0.5, 4.0);
    let r = scale * d.pick((0.08, 0.15), (0.06, 0.18));
    let trunk_h = scale * d.pick((0.5, 1.0), (0.4, 1.2));
    let segments = d.int((16, 48), (20, 64));
    let cylinder = |radius: f64, length: f64| prism(&[circle(DVec2::ZERO, radius, segments)], 0.0, length, 0, 0.0, 1.0);
    let mut node = Solid::from_mesh(&cylinder(r, trunk_h)?, "trunk")?;
    let branches = d.int((2, 4), (2, 5));
    let start = d.unit() * TAU;
    for k in 0..branches {
        let heading = start + TAU * k as f64 / branches as f64 + d.pick((-0.3, 0.3), (-0.5, 0.5));
        let tilt = d.pick((25.0, 55.0), (20.0, 65.0)).to_radians();
        let axis = DVec3::new(heading.cos(), heading.sin(), 0.0).cross(DVec3::Z).normalize();
        let map = DAffine3::from_rotation_translation(DQuat::from_axis_angle(axis, -tilt), DVec3::Z * (trunk_h - r));
        let branch = cylinder(r * d.pick((0.5, 0.8), (0.4, 0.9)), scale * d.pick((0.6, 1.2), (0.5, 1.5)))?;
        node = node.union(&Solid::from_mesh(&branch.map_positions(|p| map.transform_point3(p)), "branch")?, "node")?;
    }
    node.to_mesh()
}

/// A lumpy closed body: a sphere whose radius varies smoothly with direction.
fn blob(d: &mut Draw<impl Rng>) -> Mesh {
    let r = d.length(0.2, 3.0);
    let stretch = DVec3::new(1.0, d.pick((0.5, 1.0), (0.4, 1.0)), d.pick((0.5, 1.5), (0.4, 2.0)));
    let terms: Vec<(f64, f64, f64, f64)> = (0..d.int((2, 5), (3, 7)))
        .map(|_| {
            (
                d.pick((0.05, 0.25), (0.03, 0.3)),
                d.int((1, 4), (2, 6)) as f64,
                d.int((1, 4), (1, 6)) as f64,
                d.unit() * TAU,
            )
        })
        .collect();
    let (lat, lon) = (d.int((12, 40), (16, 56)), d.int((16, 64), (24, 96)));
    star_body(lat, lon, |theta, phi| {
        let bump: f64 = terms.iter().map(|&(a, m, n, ph)| a * (m * theta + ph).sin() * (n * phi + ph).cos()).sum();
        stretch * r * (1.0 + bump).max(0.3)
    })
}
