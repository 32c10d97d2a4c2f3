//! Island absorption: a part of a cluster cut off from its main part goes
//! to the neighbouring cluster most of its contacts belong to.
//!
//! [`majority_label`] is the one decision rule, shared with the cutting
//! stage's fine cells (islands, clipped cells, stray pieces, and the label
//! of a refined coarse cell as a whole); [`make_face_connected`] applies it
//! to voxel clusters.

use super::VoxelGraph;

/// The label with the most votes, ties to the lower label; `None` without
/// votes. `votes`: `(label, tally)`, each label at most once; a tally is any
/// ordered count (a tuple compares its first count first).
pub(crate) fn majority_label<T: Ord>(votes: impl IntoIterator<Item = (i32, T)>) -> Option<i32> {
    votes.into_iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))).map(|(label, _)| label)
}

/// Makes every cluster face-connected (6-connected): a module cut from a
/// cluster whose voxels touch only along edges or at corners falls apart
/// into pieces. Each cluster keeps its largest face-connected part; every
/// other part joins the cluster it shares the most voxel faces with (26
/// neighbours if it shares none). Repeats until nothing changes (at most 32
/// passes). Returns how many voxels changed cluster; deterministic.
pub fn make_face_connected(graph: &VoxelGraph, labels: &mut [i32]) -> usize {
    let face = |v: u32| graph.neighbours(v).filter(|&(_, w)| w == 10).map(|(u, _)| u);
    let mut changed = 0;
    for _pass in 0..32 {
        let mut component = vec![u32::MAX; graph.len()];
        let mut parts: Vec<(i32, Vec<u32>)> = Vec::new();
        for start in 0..graph.len() as u32 {
            if component[start as usize] != u32::MAX || labels[start as usize] < 0 {
                continue;
            }
            let l = labels[start as usize];
            let id = parts.len() as u32;
            let mut members = vec![start];
            component[start as usize] = id;
            let mut at = 0;
            while at < members.len() {
                let v = members[at];
                at += 1;
                for u in face(v) {
                    if component[u as usize] == u32::MAX && labels[u as usize] == l {
                        component[u as usize] = id;
                        members.push(u);
                    }
                }
            }
            parts.push((l, members));
        }
        // The largest part of each cluster stays (ties: the one found first).
        let mut main: std::collections::HashMap<i32, usize> = Default::default();
        for (i, (l, m)) in parts.iter().enumerate() {
            let e = main.entry(*l).or_insert(i);
            if m.len() > parts[*e].1.len() {
                *e = i;
            }
        }
        let mut moved = 0;
        for (i, (l, members)) in parts.iter().enumerate() {
            if main[l] == i {
                continue;
            }
            let mut votes: std::collections::BTreeMap<i32, (usize, usize)> = Default::default();
            for &v in members {
                for (u, w) in graph.neighbours(v) {
                    let other = labels[u as usize];
                    if other >= 0 && other != *l {
                        let e = votes.entry(other).or_default();
                        if w == 10 {
                            e.0 += 1
                        } else {
                            e.1 += 1
                        }
                    }
                }
            }
            if let Some(target) = majority_label(votes) {
                for &v in members {
                    labels[v as usize] = target;
                }
                moved += members.len();
            }
        }
        changed += moved;
        if moved == 0 {
            break;
        }
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_most_votes_win_and_a_tie_goes_to_the_lower_label() {
        assert_eq!(majority_label([(4, 2), (1, 3), (2, 3)]), Some(1));
        assert_eq!(majority_label([(7, (1, 0)), (3, (0, 9))]), Some(7), "face votes first");
        assert_eq!(majority_label(std::iter::empty::<(i32, u32)>()), None);
    }
}
