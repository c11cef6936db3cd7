//! The links' strains `(d − l0) / l0` as a histogram: where a model is stretched, where it is
//! squeezed, and how far — the first thing to look at when tuning stiffness.

use mass_spring_core::{Model, Vector};

/// Link counts per strain bin, over a range symmetric about zero.
#[derive(Clone, Debug, PartialEq)]
pub struct StrainHistogram {
    /// The bins span `−range … +range`.
    pub range: f32,
    /// Links per bin, from the most compressed to the most stretched.
    pub counts: Vec<u32>,
    /// Links with a rest length (the others have no strain).
    pub links: usize,
}

impl StrainHistogram {
    /// The finite strains of `model`'s acting links with a rest length.
    fn strains<V: Vector>(model: &Model<V>) -> impl Iterator<Item = f32> + '_ {
        let state = &model.masses.state;
        let links = &model.links;
        (0..links.len()).filter_map(move |l| {
            let l0 = links.law()[l].rest_length().filter(|&l0| l0 > 0.0)?;
            if !links.active[l] {
                return None;
            }
            let [a, b] = links.ends()[l];
            let d = (state[b as usize].position - state[a as usize].position).length();
            Some((d - l0) / l0).filter(|s| s.is_finite())
        })
    }

    /// The histogram of `model`'s acting links with a rest length, in `bins` bins over
    /// `±range` (strains beyond go to the end bins).
    pub fn of<V: Vector>(model: &Model<V>, bins: usize, range: f32) -> Self {
        let bins = bins.max(1);
        let mut counts = vec![0u32; bins];
        let mut n = 0;
        for strain in Self::strains(model) {
            let t = ((strain / range + 1.0) / 2.0 * bins as f32).floor();
            counts[(t.max(0.0) as usize).min(bins - 1)] += 1;
            n += 1;
        }
        StrainHistogram {
            range,
            counts,
            links: n,
        }
    }

    /// The largest `|strain|` among `model`'s acting links with a rest length (0 without).
    pub fn largest<V: Vector>(model: &Model<V>) -> f32 {
        Self::strains(model).fold(0.0, |m, s| m.max(s.abs()))
    }

    /// The strain at the centre of bin `k`.
    pub fn centre(&self, k: usize) -> f32 {
        let bins = self.counts.len() as f32;
        (2.0 * (k as f32 + 0.5) / bins - 1.0) * self.range
    }
}
