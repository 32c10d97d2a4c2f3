//! Small dense helpers: symmetric 3×3 eigen-decomposition and point-set
//! principal axes.

use glam::{DMat3, DVec3};

/// Eigenvalues (descending) and unit eigenvectors (matching columns) of a
/// symmetric 3×3 matrix, by cyclic Jacobi rotations.
pub(crate) fn symmetric_eigen(m: DMat3) -> (DVec3, DMat3) {
    let mut a = m.to_cols_array_2d(); // a[col][row], symmetric so a[i][j] works either way
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..50 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= 1e-30 * scale.max(1e-300) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
            let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in &mut a {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (row_p, row_q) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * row_p[k] - s * row_q[k];
                a[q][k] = s * row_p[k] + c * row_q[k];
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let values = DVec3::new(a[order[0]][order[0]], a[order[1]][order[1]], a[order[2]][order[2]]);
    let column = |k: usize| DVec3::new(v[0][k], v[1][k], v[2][k]);
    (values, DMat3::from_cols(column(order[0]), column(order[1]), column(order[2])))
}

/// Mean and covariance of points.
pub(crate) fn mean_and_covariance(points: &[DVec3]) -> (DVec3, DMat3) {
    let n = points.len().max(1) as f64;
    let mean = points.iter().sum::<DVec3>() / n;
    let mut c = DMat3::ZERO;
    for p in points {
        let d = *p - mean;
        c += DMat3::from_cols(d * d.x, d * d.y, d * d.z);
    }
    (mean, c * (1.0 / n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_recovers_a_rotated_diagonal() {
        let r = DMat3::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 2.0);
        let d = DMat3::from_diagonal(DVec3::new(5.0, 2.0, 0.5));
        let (values, vectors) = symmetric_eigen(r * d * r.transpose());
        assert!((values - DVec3::new(5.0, 2.0, 0.5)).abs().max_element() < 1e-12);
        for k in 0..3 {
            let e = vectors.col(k);
            assert!((e.dot(r.col(k)).abs() - 1.0).abs() < 1e-12);
        }
    }
}
