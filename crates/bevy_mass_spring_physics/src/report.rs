//! `ModelReport`: what a model does not need, measured over a run — so that a scene models no
//! more than it needs. Insert the resource and every clock step adds to it (absent, it costs
//! nothing); [`ModelReport::findings`] then says, each with the saving it would bring:
//!
//! - motion that stays in a plane or on a line (the world could have fewer dimensions);
//! - conditional links that never acted;
//! - rupture links that never came within half their limit;
//! - macro-links that never acted (gravity, drag, wind, ground, contacts);
//! - mobile masses that never moved (they could be fixed points);
//! - links whose force stayed negligible against their neighbours'.
//!
//! The facts are gathered on the solver's tables after the substeps of every clock step; a
//! rebuild of the tables (a topology change) starts the report again, since table indices move.

use bevy::prelude::*;
use mass_spring_core::{Activity, Vector};

use crate::dimension::PhysicsVector;
use crate::gravity::Gravity;
use crate::macro_links::{Drag, Ground, Wind};
use crate::solver::MassSpringSolver;

/// Relative spread, across the thinnest direction of the motion, below which the motion is
/// called flat: `sqrt(λ_min / λ_max)` of the positions' covariance.
pub const FLAT: f64 = 1e-5;
/// A mass that never moved farther than this fraction of the model's extent stayed put.
pub const STILL: f64 = 1e-6;
/// A link whose largest force stayed below this fraction of its neighbours' largest is
/// negligible.
pub const NEGLIGIBLE: f32 = 1e-3;
/// A rupture link that never came closer to its limit than this fraction of the way is far
/// from breaking.
pub const FAR_FROM_LIMIT: f32 = 0.5;

/// What a model did over a run, gathered step by step while this resource exists.
#[derive(Resource)]
pub struct ModelReport<V: PhysicsVector> {
    /// Clock steps gathered.
    steps: u64,
    /// The table rebuild the report follows.
    rebuild: u64,
    /// Where each mass started, and the farthest it went from there.
    start: Vec<Vec3>,
    farthest: Vec<f32>,
    /// Positions of the mobile masses over the run: count, sum, sum of outer products.
    count: f64,
    sum: [f64; 3],
    outer: [[f64; 3]; 3],
    /// Whether each link acted at a gathered step.
    acted: Vec<bool>,
    /// Largest force magnitude of each link.
    largest_force: Vec<f32>,
    /// Per rupture link (in the table's rupture order): its length at the start, and how far it
    /// went toward its nearest limit (0 at the start, 1 at the limit).
    rupture_start: Vec<f32>,
    rupture_progress: Vec<f32>,
    /// Macro-links seen and whether they acted: gravity, drag, wind, ground, contacts.
    macro_links: [(bool, bool); 5],
    _dimension: core::marker::PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> Default for ModelReport<V> {
    fn default() -> Self {
        ModelReport {
            steps: 0,
            rebuild: u64::MAX,
            start: Vec::new(),
            farthest: Vec::new(),
            count: 0.0,
            sum: [0.0; 3],
            outer: [[0.0; 3]; 3],
            acted: Vec::new(),
            largest_force: Vec::new(),
            rupture_start: Vec::new(),
            rupture_progress: Vec::new(),
            macro_links: [(false, false); 5],
            _dimension: core::marker::PhantomData,
        }
    }
}

/// The names of the macro-links the report follows, in its order.
const MACRO_LINKS: [&str; 5] = ["gravity", "drag", "wind", "ground", "contacts"];
const CONTACTS: usize = 4;

/// What a finding is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FindingKind {
    /// The motion stayed in a plane or on a line: the world could have fewer dimensions.
    LowerDimension,
    /// Conditional links that never acted.
    ConditionalNeverActive,
    /// Rupture links that never came within half their limit.
    RuptureFarFromLimit,
    /// A macro-link that never acted.
    MacroLinkIdle,
    /// Mobile masses that never moved.
    MotionlessMasses,
    /// Links whose force stayed negligible against their neighbours'.
    NegligibleLinks,
}

impl FindingKind {
    /// As the command's JSON spells it.
    pub fn name(self) -> &'static str {
        match self {
            FindingKind::LowerDimension => "lower-dimension",
            FindingKind::ConditionalNeverActive => "conditional-never-active",
            FindingKind::RuptureFarFromLimit => "rupture-far-from-limit",
            FindingKind::MacroLinkIdle => "macro-link-idle",
            FindingKind::MotionlessMasses => "motionless-masses",
            FindingKind::NegligibleLinks => "negligible-links",
        }
    }
}

/// One thing the model does not need.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// What it is about.
    pub kind: FindingKind,
    /// The PMat entities concerned.
    pub masses: Vec<Entity>,
    /// The Link entities concerned.
    pub links: Vec<Entity>,
    /// The macro-link concerned (`"gravity"`, `"drag"`, `"wind"`, `"ground"`, `"contacts"`).
    pub macro_link: Option<&'static str>,
    /// For [`FindingKind::LowerDimension`]: the dimension the motion needs.
    pub dimension: Option<usize>,
    /// The share of its stage's work the change would save (links of the link pass, masses of
    /// the integration, coordinates of every pass), 0 to 1.
    pub saving: f64,
    /// One sentence for a reader.
    pub detail: String,
}

impl<V: PhysicsVector> ModelReport<V> {
    /// Clock steps gathered since the report (re)started.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn restart(&mut self, solver: &MassSpringSolver<V>) {
        let model = solver.model();
        let positions = model.masses.state.iter().map(|s| s.position.to_vec3());
        self.start = positions.collect();
        self.farthest = vec![0.0; model.masses.len()];
        (self.count, self.sum, self.outer) = (0.0, [0.0; 3], [[0.0; 3]; 3]);
        self.acted = vec![false; model.links.len()];
        self.largest_force = vec![0.0; model.links.len()];
        self.rupture_start = (model.links.ruptures().iter())
            .map(|&(l, _)| model.link_length(l as usize))
            .collect();
        self.rupture_progress = vec![0.0; self.rupture_start.len()];
        self.macro_links = [(false, false); 5];
        self.steps = 0;
        self.rebuild = solver.rebuilds();
    }

    /// Adds the solver's current state to the report.
    fn gather(&mut self, solver: &MassSpringSolver<V>, macro_links: [(bool, bool); 4]) {
        if self.rebuild != solver.rebuilds() || self.start.len() != solver.model().masses.len() {
            self.restart(solver);
        }
        let model = solver.model();
        let masses = &model.masses;
        for (i, s) in masses.state.iter().enumerate() {
            if masses.is_fixed(i) {
                continue;
            }
            let x = s.position.to_vec3();
            self.farthest[i] = self.farthest[i].max(x.distance(self.start[i]));
            let x = [f64::from(x.x), f64::from(x.y), f64::from(x.z)];
            self.count += 1.0;
            for a in 0..3 {
                self.sum[a] += x[a];
                for b in 0..3 {
                    self.outer[a][b] += x[a] * x[b];
                }
            }
        }
        let links = &model.links;
        for l in 0..links.len() {
            let force = model.link_force(l).length();
            self.largest_force[l] = self.largest_force[l].max(force);
            let acts = match links.activity()[l] {
                Activity::Always => true,
                Activity::Broken => false,
                condition => condition.allows(model.link_length(l)),
            };
            self.acted[l] |= acts;
        }
        for (k, &(l, limits)) in links.ruptures().iter().enumerate() {
            let l = l as usize;
            let (d, d0) = (model.link_length(l), self.rupture_start[k]);
            let by_length = if limits.break_distance.is_finite() && limits.break_distance > d0 {
                (d - d0) / (limits.break_distance - d0)
            } else {
                0.0
            };
            let by_force = if limits.break_force.is_finite() && limits.break_force > 0.0 {
                model.link_force(l).length() / limits.break_force
            } else {
                0.0
            };
            let progress = &mut self.rupture_progress[k];
            *progress = progress.max(by_length).max(by_force);
        }
        for (seen, now) in self.macro_links.iter_mut().zip(macro_links) {
            seen.0 |= now.0;
            seen.1 |= now.1;
        }
        self.steps += 1;
    }

    /// Records that the contacts acted in a pass (their grid found a touching pair).
    pub(crate) fn contacts_acted(&mut self) {
        self.macro_links[CONTACTS] = (true, true);
    }

    /// Records that the contacts were present in a pass.
    pub(crate) fn contacts_present(&mut self) {
        self.macro_links[CONTACTS].0 = true;
    }

    /// What the model did not need over the steps gathered, each with its saving.
    pub fn findings(&self, solver: &MassSpringSolver<V>) -> Vec<Finding> {
        let model = solver.model();
        let mut findings = Vec::new();
        if self.steps == 0 || self.rebuild != solver.rebuilds() {
            return findings;
        }
        let (n_masses, n_links) = (model.masses.len(), model.links.len());
        let mass = |i: usize| solver.mass_entity(i);
        let link = |l: usize| solver.link_entity(l);
        let share = |n: usize, of: usize| if of == 0 { 0.0 } else { n as f64 / of as f64 };

        // The motion's spread along its principal directions.
        let extent = if self.count > 0.0 {
            let spread = covariance_eigenvalues(self.count, &self.sum, &self.outer);
            let largest = spread[2].max(0.0);
            if largest > 0.0 {
                let needed = (0..V::DIM)
                    .filter(|&k| (spread[2 - k].max(0.0) / largest).sqrt() >= FLAT)
                    .count();
                if needed < V::DIM {
                    let shape = if needed <= 1 {
                        "on a line"
                    } else {
                        "in a plane"
                    };
                    findings.push(Finding {
                        kind: FindingKind::LowerDimension,
                        masses: Vec::new(),
                        links: Vec::new(),
                        macro_link: None,
                        dimension: Some(needed.max(1)),
                        saving: 1.0 - needed.max(1) as f64 / V::DIM as f64,
                        detail: format!(
                            "the motion stays {shape}: a {}D world would compute {} coordinates a vector instead of {}",
                            needed.max(1),
                            needed.max(1),
                            V::DIM
                        ),
                    });
                }
            }
            largest.sqrt() * V::DIM as f64
        } else {
            0.0
        };

        let conditional: Vec<usize> = (0..n_links)
            .filter(|&l| {
                let condition = model.links.activity()[l];
                !matches!(condition, Activity::Always | Activity::Broken) && !self.acted[l]
            })
            .collect();
        if !conditional.is_empty() {
            findings.push(Finding {
                kind: FindingKind::ConditionalNeverActive,
                masses: Vec::new(),
                links: conditional.iter().filter_map(|&l| link(l)).collect(),
                macro_link: None,
                dimension: None,
                saving: share(conditional.len(), n_links),
                detail: format!(
                    "{} conditional link{} never acted: without them the link pass has {} fewer links to test",
                    conditional.len(),
                    plural(conditional.len()),
                    conditional.len()
                ),
            });
        }

        // A broken link reached its limit.
        let far: Vec<usize> = (model.links.ruptures().iter().enumerate())
            .filter(|&(k, &(l, _))| {
                let broken = model.links.activity()[l as usize] == Activity::Broken;
                !broken && self.rupture_progress[k] < FAR_FROM_LIMIT
            })
            .map(|(_, &(l, _))| l as usize)
            .collect();
        if !far.is_empty() {
            let closest = (self.rupture_progress.iter().copied())
                .filter(|p| *p < FAR_FROM_LIMIT)
                .fold(0.0f32, f32::max);
            findings.push(Finding {
                kind: FindingKind::RuptureFarFromLimit,
                masses: Vec::new(),
                links: far.iter().filter_map(|&l| link(l)).collect(),
                macro_link: None,
                dimension: None,
                saving: share(far.len(), n_links),
                detail: format!(
                    "{} rupture link{} never came within half {} limit (the closest went {:.0} % of the way): as plain links they would skip the break test and join the plain kernel",
                    far.len(),
                    plural(far.len()),
                    if far.len() == 1 { "its" } else { "their" },
                    100.0 * closest
                ),
            });
        }

        for (k, &(present, acted)) in self.macro_links.iter().enumerate() {
            if present && !acted {
                findings.push(Finding {
                    kind: FindingKind::MacroLinkIdle,
                    masses: Vec::new(),
                    links: Vec::new(),
                    macro_link: Some(MACRO_LINKS[k]),
                    dimension: None,
                    saving: 0.0,
                    detail: format!(
                        "{} never acted: removing its resource removes its pass over the {n_masses} masses",
                        MACRO_LINKS[k]
                    ),
                });
            }
        }

        let still = (STILL * extent).max(f64::from(f32::EPSILON) * 1e-3);
        let motionless: Vec<usize> = (0..n_masses)
            .filter(|&i| !model.masses.is_fixed(i) && f64::from(self.farthest[i]) <= still)
            .collect();
        if !motionless.is_empty() {
            findings.push(Finding {
                kind: FindingKind::MotionlessMasses,
                masses: motionless.iter().filter_map(|&i| mass(i)).collect(),
                links: Vec::new(),
                macro_link: None,
                dimension: None,
                saving: share(motionless.len(), n_masses),
                detail: format!(
                    "{} mobile mass{} never moved farther than {still:.1e}: as fixed points they would not be integrated",
                    motionless.len(),
                    if motionless.len() == 1 { "" } else { "es" }
                ),
            });
        }

        // A link's neighbours are the links that share one of its masses.
        let incidence = mass_spring_core::Incidence::new(n_masses, model.links.ends());
        // Links that never acted are reported above, as conditional or broken.
        let negligible: Vec<usize> = (0..n_links)
            .filter(|&l| self.acted[l])
            .filter(|&l| {
                let [a, b] = model.links.ends()[l];
                let neighbours = (incidence.of(a as usize).iter())
                    .chain(incidence.of(b as usize))
                    // Entries are `link << 1 | side`.
                    .map(|&m| (m >> 1) as usize)
                    .filter(|&m| m != l);
                let strongest = neighbours
                    .map(|m| self.largest_force[m])
                    .fold(0.0f32, f32::max);
                strongest > 0.0 && self.largest_force[l] < NEGLIGIBLE * strongest
            })
            .collect();
        if !negligible.is_empty() {
            findings.push(Finding {
                kind: FindingKind::NegligibleLinks,
                masses: Vec::new(),
                links: negligible.iter().filter_map(|&l| link(l)).collect(),
                macro_link: None,
                dimension: None,
                saving: share(negligible.len(), n_links),
                detail: format!(
                    "{} link{} never pulled harder than {} of their neighbours' strongest: the link pass would have {} fewer links",
                    negligible.len(),
                    plural(negligible.len()),
                    NEGLIGIBLE,
                    negligible.len()
                ),
            });
        }
        findings
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// Eigenvalues, rising, of the covariance of `count` points from their sums.
fn covariance_eigenvalues(count: f64, sum: &[f64; 3], outer: &[[f64; 3]; 3]) -> [f64; 3] {
    let mean = sum.map(|s| s / count);
    let c = |a: usize, b: usize| outer[a][b] / count - mean[a] * mean[b];
    let m = bevy::math::DMat3::from_cols_array(&[
        c(0, 0),
        c(1, 0),
        c(2, 0),
        c(0, 1),
        c(1, 1),
        c(2, 1),
        c(0, 2),
        c(1, 2),
        c(2, 2),
    ]);
    symmetric_eigenvalues(m)
}

/// Eigenvalues, rising, of a symmetric 3×3 matrix (Jacobi rotations).
fn symmetric_eigenvalues(m: bevy::math::DMat3) -> [f64; 3] {
    let mut a = m.to_cols_array_2d();
    for _ in 0..50 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        if off <= 1e-300 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() <= 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
            let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A ← Jᵀ A J, J the rotation in the (p, q) plane.
            let mut b = a;
            for k in 0..3 {
                b[k][p] = c * a[k][p] - s * a[k][q];
                b[k][q] = s * a[k][p] + c * a[k][q];
            }
            let mut d = b;
            for k in 0..3 {
                d[p][k] = c * b[p][k] - s * b[q][k];
                d[q][k] = s * b[p][k] + c * b[q][k];
            }
            a = d;
        }
    }
    let mut e = [a[0][0], a[1][1], a[2][2]];
    e.sort_by(f64::total_cmp);
    e
}

/// Adds the solver's state to the report, once per clock step.
pub(crate) fn gather_report<V: PhysicsVector>(
    mut report: ResMut<ModelReport<V>>,
    solver: Res<MassSpringSolver<V>>,
    gravity: Option<Res<Gravity<V>>>,
    drag: Option<Res<Drag>>,
    wind: Option<Res<Wind<V>>>,
    ground: Option<Res<Ground<V>>>,
) {
    let masses = &solver.model().masses;
    let feels = |mask: u32| (0..masses.len()).filter(move |&i| masses.feels(i, mask));
    let gravity = gravity.map_or((false, false), |g| {
        let pulls = g.acceleration.to_dense().length_squared() > 0.0;
        (true, pulls && feels(g.groups).next().is_some())
    });
    let drag = drag.map_or((false, false), |d| {
        let moving = |i: usize| masses.state[i].velocity.length_squared() > 0.0;
        (true, d.coefficient > 0.0 && feels(d.groups).any(moving))
    });
    let wind = wind.map_or((false, false), |w| {
        (
            true,
            w.coefficient > 0.0 && feels(w.groups).next().is_some(),
        )
    });
    let ground = ground.map_or((false, false), |g| {
        let touches = |i: usize| {
            let x = masses.state[i].position;
            g.planes.iter().any(|p| {
                let n = p.normal.to_dense();
                let len = n.length();
                len > 0.0 && n.dot(x) / len - p.offset < masses.radius[i]
            })
        };
        (true, feels(g.groups).any(touches))
    });
    report.gather(&solver, [gravity, drag, wind, ground]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eigenvalues_of_a_rotated_diagonal_matrix_are_its_diagonal() {
        let r = bevy::math::DMat3::from_euler(bevy::math::EulerRot::XYZ, 0.3, -1.1, 0.7);
        let d = bevy::math::DMat3::from_diagonal(bevy::math::DVec3::new(4.0, 1e-9, 0.25));
        let e = symmetric_eigenvalues(r * d * r.transpose());
        for (got, want) in e.iter().zip([1e-9, 0.25, 4.0]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
    }
}
