//! The two models of the comparison, as plain tables every engine builds from: a pinned cloth
//! and a long rope, with one set of physical parameters.

use glam::Vec3;

/// The model's parameters, given in algorithmic units as the issue states them (`Ka = h² k/m`,
/// `Za = h z/m`), with the physical values every engine is given.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    /// Step (s): 1 kHz.
    pub h: f32,
    /// Mass of each mobile mass (kg).
    pub mass: f32,
    /// `Ka = h² k/m`.
    pub ka: f32,
    /// `Za = h z/m`.
    pub za: f32,
    /// Gravity along −y (m/s²).
    pub gravity: f32,
}

impl Params {
    /// Issue 10's model: 1 kHz, `k = 0.1 m/h²`, `z = 0.001 m/h`, 1 kg masses, Earth's gravity.
    pub const ISSUE_10: Params = Params {
        h: 1e-3,
        mass: 1.0,
        ka: 0.1,
        za: 0.001,
        gravity: 9.81,
    };

    /// Stiffness `k = Ka m/h²` (N/m).
    pub fn stiffness(&self) -> f32 {
        self.ka * self.mass / (self.h * self.h)
    }

    /// Damping `z = Za m/h` (N·s/m).
    pub fn damping(&self) -> f32 {
        self.za * self.mass / self.h
    }
}

/// Masses (positions, pinned or not) and links (pairs of mass indices), at rest at the start.
#[derive(Clone, Debug)]
pub struct Scene {
    /// What the tables call it.
    pub name: String,
    /// What the charts call its kind: `cloth` or `rope`.
    pub kind: &'static str,
    /// Its size: the cloth's side, the rope's masses.
    pub size: usize,
    /// Start position of each mass.
    pub positions: Vec<Vec3>,
    /// True for a pinned (fixed) mass.
    pub pinned: Vec<bool>,
    /// The links, as pairs of mass indices.
    pub links: Vec<[u32; 2]>,
}

/// Spacing of the masses at rest (m).
const SPACING: f32 = 0.01;

impl Scene {
    /// A `side × side` cloth in the horizontal x-z plane: structural links along both axes and
    /// the two shear diagonals of each square, its two corners of the first row pinned.
    pub fn cloth(side: usize) -> Scene {
        let mut positions = Vec::with_capacity(side * side);
        let mut pinned = Vec::with_capacity(side * side);
        for j in 0..side {
            for i in 0..side {
                positions.push(Vec3::new(i as f32 * SPACING, 0.0, j as f32 * SPACING));
                pinned.push(j == 0 && (i == 0 || i + 1 == side));
            }
        }
        let id = |i: usize, j: usize| (j * side + i) as u32;
        // Row by row, a kind of link at a time (along the row, down, both diagonals): eight
        // links in a row join consecutive masses, the order `benches/step.rs` builds.
        let mut links = Vec::new();
        for j in 0..side {
            links.extend((0..side - 1).map(|i| [id(i, j), id(i + 1, j)]));
            if j + 1 < side {
                links.extend((0..side).map(|i| [id(i, j), id(i, j + 1)]));
                links.extend((0..side - 1).map(|i| [id(i, j), id(i + 1, j + 1)]));
                links.extend((0..side - 1).map(|i| [id(i + 1, j), id(i, j + 1)]));
            }
        }
        Scene {
            name: format!("cloth {side}×{side}"),
            kind: "cloth",
            size: side,
            positions,
            pinned,
            links,
        }
    }

    /// A rope of `masses` masses along x, both ends pinned: it sags under gravity.
    pub fn rope(masses: usize) -> Scene {
        let positions = (0..masses)
            .map(|i| Vec3::new(i as f32 * SPACING, 0.0, 0.0))
            .collect();
        let pinned = (0..masses).map(|i| i == 0 || i + 1 == masses).collect();
        let links = (1..masses as u32).map(|i| [i - 1, i]).collect();
        Scene {
            name: format!("rope {masses}"),
            kind: "rope",
            size: masses,
            positions,
            pinned,
            links,
        }
    }

    /// Rest length of each link: its length at the start.
    pub fn rest_length(&self, [a, b]: [u32; 2]) -> f32 {
        self.positions[a as usize].distance(self.positions[b as usize])
    }

    /// Mean height of the masses not pinned, from any engine's positions.
    pub fn mean_height(&self, heights: impl Iterator<Item = f32>) -> f32 {
        let (sum, n) = heights
            .zip(&self.pinned)
            .filter(|&(_, &p)| !p)
            .fold((0.0_f64, 0_u32), |(s, n), (y, _)| (s + f64::from(y), n + 1));
        (sum / f64::from(n.max(1))) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cloth_has_the_issue_counts_and_two_pinned_corners() {
        let c = Scene::cloth(128);
        // 2·127·128 structural + 2·127² shear.
        assert_eq!(c.links.len(), 2 * 127 * 128 + 2 * 127 * 127);
        assert_eq!(c.pinned.iter().filter(|&&p| p).count(), 2);
        let r = Scene::rope(10_000);
        assert_eq!(r.links.len(), 9_999);
        assert!((r.rest_length(r.links[17]) - SPACING).abs() < 1e-6);
    }

    #[test]
    fn the_physical_parameters_are_the_algorithmic_ones() {
        let p = Params::ISSUE_10;
        // k = 0.1 · 1 kg / (1 ms)² = 1e5 N/m; z = 0.001 · 1 kg / 1 ms = 1 N·s/m.
        assert!((p.stiffness() - 1e5).abs() < 1.0);
        assert!((p.damping() - 1.0).abs() < 1e-4);
    }
}
