//! The one union-find (disjoint-set forest) over `0..n`, for grouping
//! vertices, nodes or cell groups into connected parts.
//!
//! Invariants:
//! - the smaller root wins: [`UnionFind::union`] links the larger of the two
//!   roots under the smaller, so every set's root is its smallest member,
//!   whatever order the unions come in (callers number groups by it);
//! - [`UnionFind::find`] halves the path on the way (every visited element
//!   is linked to its grandparent), which changes no root.

/// A disjoint-set forest over `0..n`: `parent[i]` is `i`'s parent, a root
/// its own.
#[derive(Debug, Clone)]
pub(crate) struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    /// `n` singletons.
    pub(crate) fn new(n: usize) -> Self {
        UnionFind { parent: (0..n as u32).collect() }
    }

    /// The root of `x`: the smallest member of its set.
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        let p = &mut self.parent;
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }

    /// Joins the sets of `a` and `b` (the larger root under the smaller);
    /// whether they were apart.
    pub(crate) fn union(&mut self, a: u32, b: u32) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        self.parent[ra.max(rb) as usize] = ra.min(rb);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_set_is_rooted_at_its_smallest_member_whatever_the_order() {
        let mut sets = UnionFind::new(8);
        assert!(sets.union(6, 3));
        assert!(sets.union(7, 5));
        assert!(sets.union(5, 6));
        assert!(!sets.union(7, 3), "already one set");
        assert!(sets.union(1, 2));
        let roots: Vec<u32> = (0..8).map(|x| sets.find(x)).collect();
        assert_eq!(roots, [0, 1, 1, 3, 4, 3, 3, 3]);
    }
}
