//! Which pairs of masses do not touch: those joined by a chain of at most `k` links. A cloth's
//! masses then collide with the rest of their own sheet — its folds — but not with the
//! neighbours their links already hold apart, so the contact radius can be the cloth's spacing.

/// The masses within `k` links of each mass, sorted (a compressed table).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Exclusion {
    start: Vec<u32>,
    near: Vec<u32>,
    hops: u32,
}

impl Exclusion {
    /// The pairs of `masses` masses joined by a chain of at most `hops` of the links `ends`
    /// (`hops = 1`: the masses a link joins; 0: no pair is excluded).
    pub fn within_links(masses: usize, ends: &[[u32; 2]], hops: u32) -> Exclusion {
        // The graph's adjacency, both directions.
        let mut degree = vec![0u32; masses + 1];
        for &[a, b] in ends {
            if (a as usize) < masses && (b as usize) < masses {
                degree[a as usize + 1] += 1;
                degree[b as usize + 1] += 1;
            }
        }
        for i in 0..masses {
            degree[i + 1] += degree[i];
        }
        let mut adjacent = vec![0u32; degree[masses] as usize];
        let mut fill = degree.clone();
        for &[a, b] in ends {
            if (a as usize) < masses && (b as usize) < masses {
                adjacent[fill[a as usize] as usize] = b;
                fill[a as usize] += 1;
                adjacent[fill[b as usize] as usize] = a;
                fill[b as usize] += 1;
            }
        }
        // Breadth-first from each mass, `hops` deep.
        let mut start = Vec::with_capacity(masses + 1);
        let mut near = Vec::new();
        let mut seen = vec![u32::MAX; masses];
        let (mut frontier, mut next) = (Vec::new(), Vec::new());
        start.push(0);
        for i in 0..masses {
            let first = near.len();
            seen[i] = i as u32;
            frontier.clear();
            frontier.push(i as u32);
            for _ in 0..hops {
                next.clear();
                for &m in &frontier {
                    let m = m as usize;
                    for &j in &adjacent[degree[m] as usize..degree[m + 1] as usize] {
                        if seen[j as usize] != i as u32 {
                            seen[j as usize] = i as u32;
                            near.push(j);
                            next.push(j);
                        }
                    }
                }
                core::mem::swap(&mut frontier, &mut next);
            }
            near[first..].sort_unstable();
            start.push(near.len() as u32);
        }
        Exclusion { start, near, hops }
    }

    /// True when masses `i` and `j` are within the table's `k` links of each other.
    #[inline]
    pub fn excludes(&self, i: usize, j: u32) -> bool {
        match (self.start.get(i), self.start.get(i + 1)) {
            (Some(&a), Some(&b)) => self.near[a as usize..b as usize].binary_search(&j).is_ok(),
            _ => false,
        }
    }

    /// The `k` it was built for.
    pub fn hops(&self) -> u32 {
        self.hops
    }

    /// Number of masses it covers.
    pub fn masses(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_neighbours_by_hops() {
        // 0 - 1 - 2 - 3 - 4, and 5 alone.
        let ends = [[0, 1], [1, 2], [2, 3], [3, 4]];
        let one = Exclusion::within_links(6, &ends, 1);
        assert!(one.excludes(2, 1) && one.excludes(2, 3) && !one.excludes(2, 4));
        assert!(!one.excludes(2, 2), "a mass is not its own neighbour");
        let two = Exclusion::within_links(6, &ends, 2);
        assert!(two.excludes(0, 2) && !two.excludes(0, 3) && two.excludes(4, 2));
        assert!(!two.excludes(5, 0) && !two.excludes(0, 5));
        let none = Exclusion::within_links(6, &ends, 0);
        assert!(!none.excludes(0, 1));
        // Out of the table: nothing is excluded.
        assert!(!two.excludes(17, 0));
    }

    #[test]
    fn cloth_counts_within_two_links() {
        // A 5 × 5 grid of structural links: within two links of the centre are the 12 masses
        // of the diamond |di| + |dj| <= 2.
        let at = |i: u32, j: u32| j * 5 + i;
        let mut ends = Vec::new();
        for j in 0..5 {
            for i in 0..5 {
                if i + 1 < 5 {
                    ends.push([at(i, j), at(i + 1, j)]);
                }
                if j + 1 < 5 {
                    ends.push([at(i, j), at(i, j + 1)]);
                }
            }
        }
        let two = Exclusion::within_links(25, &ends, 2);
        let centre = at(2, 2) as usize;
        let count = (0..25).filter(|&j| two.excludes(centre, j)).count();
        assert_eq!(count, 12);
    }
}
