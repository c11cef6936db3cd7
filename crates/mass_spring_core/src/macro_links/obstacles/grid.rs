//! The broad phase of obstacles: a uniform grid over their bounding boxes, so that a mass tests
//! only the obstacles whose box covers its cell (and the unbounded ones: planes).
//!
//! Cells are sized from the obstacles (the median box, grown until the grid has at most a few
//! cells per obstacle), each obstacle is listed in every cell its box overlaps, in obstacle
//! order (a counting sort), and a mass outside the grid tests only the unbounded obstacles.

use glam::{Mat3, Quat, Vec3, Vec3A};

use super::{Obstacle, Placed};

/// Cells of the grid per obstacle, at most (plus a constant): bounds the tables' size.
const CELLS_PER_OBSTACLE: usize = 4;
/// An obstacle covering more cells than this is tested by every mass instead.
const MAX_CELLS_EACH: usize = 512;

/// The grid, kept between calls so that its tables are reused.
#[derive(Clone, Debug, Default)]
pub struct ObstacleGrid {
    /// The obstacles of the last call, placed for queries.
    pub(crate) placed: Vec<Placed>,
    /// Obstacles every mass tests (unbounded, or too large for the grid).
    everywhere: Vec<u32>,
    /// Coordinates of the model the grid was built for.
    dim: usize,
    origin: Vec3,
    inv_cell: f32,
    dims: [usize; 3],
    /// `dims` as floats: the grid's extent in cells.
    extent: Vec3A,
    /// Cell `c` lists `listed[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    listed: Vec<u32>,
    /// Cell range of each bounded obstacle (scratch).
    ranges: Vec<Option<([usize; 3], [usize; 3])>>,
    /// Size of each bounded obstacle, and the fill cursor of each cell (scratch: rebuilt at
    /// every pass, allocated once).
    sizes: Vec<f32>,
    fill: Vec<u32>,
}

impl ObstacleGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Places `obstacles` for a model of `dim` coordinates whose largest radius is `r_max`,
    /// and lists them by cell.
    pub(crate) fn build(&mut self, obstacles: &[Obstacle], r_max: f32, dim: usize) {
        self.placed.clear();
        self.everywhere.clear();
        self.start.clear();
        self.listed.clear();
        self.placed
            .extend(obstacles.iter().map(|o| place(o, r_max, dim)));
        // The grid's extent and cell size, from the bounded obstacles, in the model's
        // coordinates only (the others are one cell thick).
        let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ZERO);
        let mut sizes = core::mem::take(&mut self.sizes);
        sizes.clear();
        for (a, b) in self.placed.iter().filter_map(|p| p.bounds) {
            for d in 0..dim {
                lo[d] = if sizes.is_empty() {
                    a[d]
                } else {
                    lo[d].min(a[d])
                };
                hi[d] = if sizes.is_empty() {
                    b[d]
                } else {
                    hi[d].max(b[d])
                };
            }
            sizes.push((0..dim).map(|d| b[d] - a[d]).fold(0.0_f32, f32::max));
        }
        if sizes.is_empty() {
            self.everywhere.extend(0..self.placed.len() as u32);
            self.sizes = sizes;
            return;
        }
        let mid = sizes.len() / 2;
        let median = *sizes.select_nth_unstable_by(mid, f32::total_cmp).1;
        let extent = hi - lo;
        let mut cell = median
            .max(extent.max_element() / 1024.0)
            .max(f32::MIN_POSITIVE);
        let budget = CELLS_PER_OBSTACLE * sizes.len() + 64;
        self.sizes = sizes;
        let dims = loop {
            let d = [0, 1, 2].map(|a| {
                if a < dim {
                    ((extent[a] / cell) as usize).saturating_add(1)
                } else {
                    1
                }
            });
            let cells = d.iter().try_fold(1usize, |n, &x| n.checked_mul(x));
            if cells.is_some_and(|n| n <= budget) {
                break d;
            }
            cell *= 1.5;
        };
        self.dim = dim;
        self.origin = lo;
        self.inv_cell = 1.0 / cell;
        self.dims = dims;
        self.extent = Vec3A::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let cells = dims[0] * dims[1] * dims[2];
        self.start.resize(cells + 1, 0);
        // Count, then fill in obstacle order (a counting sort: stable).
        self.ranges.clear();
        for (k, p) in self.placed.iter().enumerate() {
            let range = p.bounds.map(|(a, b)| (self.cell_of(a), self.cell_of(b)));
            let range = range.filter(|(c0, c1)| {
                (0..3).map(|d| c1[d] - c0[d] + 1).product::<usize>() <= MAX_CELLS_EACH
            });
            match range {
                Some((c0, c1)) => {
                    for c in cells_between(dims, c0, c1) {
                        self.start[c + 1] += 1;
                    }
                }
                None => self.everywhere.push(k as u32),
            }
            self.ranges.push(range);
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.listed.resize(self.start[cells] as usize, 0);
        let mut fill = core::mem::take(&mut self.fill);
        fill.clear();
        fill.extend_from_slice(&self.start[..cells]);
        for (k, range) in self.ranges.iter().enumerate() {
            if let Some((c0, c1)) = *range {
                for c in cells_between(dims, c0, c1) {
                    self.listed[fill[c] as usize] = k as u32;
                    fill[c] += 1;
                }
            }
        }
        self.fill = fill;
    }

    /// The cell of a point (clamped to the grid).
    fn cell_of(&self, p: Vec3) -> [usize; 3] {
        let c = (p - self.origin) * self.inv_cell;
        [0, 1, 2].map(|d| {
            if d < self.dim {
                (c[d].max(0.0) as usize).min(self.dims[d] - 1)
            } else {
                0
            }
        })
    }

    /// The obstacles a mass at `p` may touch: those listed in its cell, then those everywhere,
    /// each list in obstacle order.
    #[inline]
    pub(crate) fn near(&self, p: Vec3) -> impl Iterator<Item = u32> + '_ {
        let mut cell: &[u32] = &[];
        if !self.start.is_empty() {
            // The six comparisons at once, one branch (unpredictable for masses scattered
            // around the obstacles). Coordinates the model lacks are 0 in `p` and the origin,
            // and 1 cell wide.
            let c = Vec3A::from((p - self.origin) * self.inv_cell);
            if (c.cmpge(Vec3A::ZERO) & c.cmplt(self.extent)).all() {
                // Inside, each coordinate's floor is its cell (what `cell_of` would clamp to).
                let [x, y, z] = c.to_array().map(|c| c as usize);
                let k = (z * self.dims[1] + y) * self.dims[0] + x;
                cell = &self.listed[self.start[k] as usize..self.start[k + 1] as usize];
            }
        }
        cell.iter().chain(&self.everywhere).copied()
    }
}

/// Indices of the cells from `c0` to `c1` (inclusive), x fastest.
fn cells_between(dims: [usize; 3], c0: [usize; 3], c1: [usize; 3]) -> impl Iterator<Item = usize> {
    (c0[2]..=c1[2]).flat_map(move |z| {
        (c0[1]..=c1[1])
            .flat_map(move |y| (c0[0]..=c1[0]).map(move |x| (z * dims[1] + y) * dims[0] + x))
    })
}

/// An obstacle placed for a model of `dim` coordinates: out-of-model coordinates of its
/// position and velocity dropped, its rotation reduced to the turn the model can see (about `z`
/// in 2D, none in 1D), its bounding box grown by `r_max`.
fn place(o: &Obstacle, r_max: f32, dim: usize) -> Placed {
    let keep = |v: Vec3| {
        let mut out = Vec3::ZERO;
        for d in 0..dim.min(3) {
            out[d] = v[d];
        }
        out
    };
    let rotation = match dim {
        1 => Quat::IDENTITY,
        2 => {
            let q = o.rotation.normalize();
            Quat::from_rotation_z(2.0 * q.z.atan2(q.w))
        }
        _ => o.rotation.normalize(),
    };
    let rotation = if rotation.is_finite() {
        Mat3::from_quat(rotation)
    } else {
        Mat3::IDENTITY
    };
    let position = keep(o.position);
    let angular_velocity = match dim {
        1 => Vec3::ZERO,
        2 => Vec3::new(0.0, 0.0, o.angular_velocity.z),
        _ => o.angular_velocity,
    };
    let shape = o.shape.for_dimension(dim);
    let bounds = shape.half_size(rotation).map(|h| {
        let h = keep(h) + Vec3::splat(r_max);
        (position - h, position + h)
    });
    // Outside the model's coordinates, the box spans everything (a 2D mass has z = 0).
    let bounds = bounds.map(|(mut a, mut b)| {
        for d in dim..3 {
            a[d] = f32::MIN;
            b[d] = f32::MAX;
        }
        (a, b)
    });
    Placed {
        shape,
        position,
        rotation,
        inverse: rotation.transpose(),
        velocity: keep(o.velocity),
        angular_velocity,
        law: o.law,
        groups: o.groups,
        bounds,
    }
}
