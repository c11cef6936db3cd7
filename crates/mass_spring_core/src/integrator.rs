//! Time integration: the one seam through which every scheme updates the mass table.
//!
//! A step is one or more *passes*; each pass evaluates every force (macro-links, then links) at
//! the state the previous pass left, then calls [`Integrator::integrate_pass`]. One-pass schemes
//! keep the course notes' execution modularity (links, then masses, each in any order); RK4 and
//! velocity Verlet need more passes; implicit Euler solves a system over the whole model.
//!
//! | scheme | order | force passes | stability, undamped (`Ka = h² k/m`) | modular |
//! | --- | --- | --- | --- | --- |
//! | LeapFrog (default) | 2 | 1 | `Ka < 4`; damped: `Ka + 2 Za < 4` | yes |
//! | symplectic Euler | 1 | 1 | `Ka < 4` | yes |
//! | explicit Euler | 1 | 1 | never (`|r|² = 1 + Ka`); damped: needs `Ka < Za` | yes |
//! | velocity Verlet | 2 | 2 | `Ka < 4` (damped: a larger region, see `docs/lab/stability.png`) | yes |
//! | RK4 | 4 | 4 | `ω h ≤ 2√2`, i.e. `Ka ≤ 8` | yes |
//! | implicit Euler | 1 | 1 + CG | unconditional; energy × `1/(1+Ka)` per step | no |

use crate::law::Elastic;
use crate::model::{Model, State};
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// A time-integration scheme.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Integrator {
    /// Second-order explicit LeapFrog with staggered velocities (the course notes' scheme):
    /// `v(n+½) = v(n−½) + h F(n)/m`, then `x(n+1) = x(n) + h v(n+½)`.
    ///
    /// The stored velocity is the half step behind the position, i.e. the backward difference
    /// `(x(n) − x(n−1))/h` the course notes' damper uses. For a mass on a spring-damper to a fixed point
    /// this gives `x(n+1) = (2 − Ka − Za) x(n) − (1 − Za) x(n−1)`: stable iff `Ka > 0`, `Za ≥ 0`,
    /// `Ka + 2 Za < 4`; undamped, `cos(ω_d h) = 1 − Ka/2`. A mass whose velocity was just set
    /// (spawned or edited) starts with the half step `v(h/2) = v0 + (h/2) a0`, which makes the
    /// scheme second order (and free fall exact).
    #[default]
    LeapFrog,
    /// Symplectic (semi-implicit) Euler: `v += h a(x, v)`, then `x += h v`. The same update as
    /// LeapFrog without the half-step start: first order.
    SymplecticEuler,
    /// Explicit (forward) Euler: `x += h v`, `v += h a`, both from the old state. First order,
    /// unstable without enough damping.
    ExplicitEuler,
    /// Velocity Verlet, kick–drift–kick with synchronous velocities; the second kick uses the
    /// forces at the new positions (a second pass). Second order.
    VelocityVerlet,
    /// Classical fourth-order Runge–Kutta (four passes).
    Rk4,
    /// Backward Euler on the system linearised at the start of the step (Baraff–Witkin):
    /// `(M − h D − h² K) Δv = h (F + h K v)`, solved by conjugate gradients with the springs'
    /// and dampers' Jacobians assembled per link. Macro-links are taken explicitly.
    ImplicitEuler {
        /// Conjugate-gradient iterations at most.
        max_iterations: u32,
        /// Stop when the residual norm falls below this fraction of the right-hand side's.
        tolerance: f32,
    },
}

impl Integrator {
    /// Implicit Euler with a tight solve (200 iterations, 1e-6).
    pub const IMPLICIT_EULER: Integrator = Integrator::ImplicitEuler {
        max_iterations: 200,
        tolerance: 1e-6,
    };

    /// Every scheme, in the order the docs list them.
    pub const ALL: [Integrator; 6] = [
        Integrator::LeapFrog,
        Integrator::SymplecticEuler,
        Integrator::ExplicitEuler,
        Integrator::VelocityVerlet,
        Integrator::Rk4,
        Integrator::IMPLICIT_EULER,
    ];

    /// Force evaluations per step.
    pub fn passes(self) -> u32 {
        match self {
            Integrator::Rk4 => 4,
            Integrator::VelocityVerlet => 2,
            _ => 1,
        }
    }

    /// For the one-pass kick-then-drift schemes ([`kick_drift`]), whether a fresh mass starts
    /// with a half kick: `Some(true)` for LeapFrog, `Some(false)` for symplectic Euler, `None`
    /// for the others (the fused steps run for these two only).
    pub(crate) fn kick_drift_half_start(self) -> Option<bool> {
        match self {
            Integrator::LeapFrog => Some(true),
            Integrator::SymplecticEuler => Some(false),
            _ => None,
        }
    }

    /// Whether a step of this scheme runs fused — one parallel region on several threads, one
    /// sweep on one ([`crate::Model::step_fused`]): LeapFrog and symplectic Euler.
    pub fn fuses(self) -> bool {
        self.kick_drift_half_start().is_some()
    }

    /// Order of accuracy.
    pub fn order(self) -> u32 {
        match self {
            Integrator::LeapFrog | Integrator::VelocityVerlet => 2,
            Integrator::Rk4 => 4,
            _ => 1,
        }
    }

    /// Name of the scheme, as the scene format and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::LeapFrog => "leapfrog",
            Integrator::SymplecticEuler => "symplectic-euler",
            Integrator::ExplicitEuler => "explicit-euler",
            Integrator::VelocityVerlet => "velocity-verlet",
            Integrator::Rk4 => "rk4",
            Integrator::ImplicitEuler { .. } => "implicit-euler",
        }
    }

    /// The scheme a name stands for.
    pub fn from_name(name: &str) -> Option<Self> {
        Integrator::ALL.into_iter().find(|i| i.name() == name)
    }

    /// Advances the model after force pass `pass` (`0..passes()`), from the forces in
    /// `masses.force`. After the last pass the step is complete. Fixed points do not move.
    /// Returns false if any state became non-finite.
    pub fn integrate_pass<V: Vector>(
        self,
        model: &mut Model<V>,
        pass: u32,
        h: f32,
        par: &Parallelism,
    ) -> bool {
        let last = pass + 1 == self.passes();
        let (masses, links, _) = model.parts_mut_scratch();
        let (force, inv_mass) = (&masses.force, &masses.inv_mass);
        match self {
            Integrator::LeapFrog | Integrator::SymplecticEuler => {
                let half_start = self == Integrator::LeapFrog;
                let fresh = &mut masses.fresh;
                let state = &mut masses.state;
                let update = |s: &mut State<V>, f: V, w: f32, fresh: bool| {
                    kick_drift(s, f, w, fresh, h, half_start)
                };
                let finite = if par.splits(state.len()) {
                    par.all(state, |i, s| update(s, force[i], inv_mass[i], fresh[i]))
                } else {
                    // The sweep's loop (eight lanes wide where AVX runs, in 1D, 2D and 3D).
                    kick_drift_all(state, force, inv_mass, fresh, h, half_start)
                };
                fresh.fill(false);
                finite
            }
            Integrator::ExplicitEuler => par.all(&mut masses.state, |i, s| {
                let w = inv_mass[i];
                if w > 0.0 {
                    s.position += s.velocity * h;
                    s.velocity += force[i] * (h * w);
                }
                finite_state(s)
            }),
            Integrator::VelocityVerlet => {
                let start = &mut masses.scratch.start;
                if pass == 0 {
                    start.clone_from(&masses.state);
                    par.all(&mut masses.state, |i, s| {
                        let w = inv_mass[i];
                        if w > 0.0 {
                            s.velocity += force[i] * (0.5 * h * w);
                            s.position += s.velocity * h;
                        }
                        finite_state(s)
                    })
                } else {
                    par.all(&mut masses.state, |i, s| {
                        let w = inv_mass[i];
                        if w > 0.0 {
                            s.velocity += force[i] * (0.5 * h * w);
                        }
                        finite_state(s)
                    })
                }
            }
            Integrator::Rk4 => {
                let scratch = &mut masses.scratch;
                if pass == 0 {
                    scratch.start.clone_from(&masses.state);
                    scratch.sum.clear();
                    scratch.sum.resize(masses.state.len(), State::default());
                }
                // Stage k (pass) slope (v, a), weights 1, 2, 2, 1; next stage at c h.
                let weight = if pass == 0 || last { 1.0 } else { 2.0 };
                let c = if pass < 2 { 0.5 * h } else { h };
                let (start, sum) = (&scratch.start, &mut scratch.sum);
                let state = &mut masses.state;
                let mut finite = true;
                for i in 0..state.len() {
                    let w = inv_mass[i];
                    if w <= 0.0 {
                        continue;
                    }
                    let slope_x = state[i].velocity;
                    let slope_v = force[i] * w;
                    sum[i].position += slope_x * weight;
                    sum[i].velocity += slope_v * weight;
                    let s0 = start[i];
                    state[i] = if last {
                        State {
                            position: s0.position + sum[i].position * (h / 6.0),
                            velocity: s0.velocity + sum[i].velocity * (h / 6.0),
                        }
                    } else {
                        State {
                            position: s0.position + slope_x * c,
                            velocity: s0.velocity + slope_v * c,
                        }
                    };
                    finite &= finite_state(&mut state[i]);
                }
                finite
            }
            Integrator::ImplicitEuler {
                max_iterations,
                tolerance,
            } => implicit_euler(masses, links, h, max_iterations, tolerance),
        }
    }
}

/// One mass's LeapFrog (`half_start`) or symplectic Euler update from its force `f` and inverse
/// mass `w`: the velocity kicked (by half a step for a LeapFrog mass whose velocity was just
/// set, `fresh`) and flushed of tiny coordinates, then the position drifted. Fixed points
/// (`w = 0`) stay. Returns whether the state is finite.
#[inline(always)]
pub(crate) fn kick_drift<V: Vector>(
    s: &mut State<V>,
    f: V,
    w: f32,
    fresh: bool,
    h: f32,
    half_start: bool,
) -> bool {
    if w > 0.0 {
        let kick = if half_start && fresh { 0.5 * h } else { h };
        s.velocity = (s.velocity + f * (kick * w)).flush_tiny();
        s.position += s.velocity * h;
    }
    finite_state(s)
}

/// [`kick_drift`] for each mass of the rows `state`, `force`, `inv_mass` and `fresh` (the same
/// masses'). Returns whether every state is finite.
#[inline(always)]
pub(crate) fn kick_drift_all<V: Vector>(
    state: &mut [State<V>],
    force: &[V],
    inv_mass: &[f32],
    fresh: &[bool],
    h: f32,
    half_start: bool,
) -> bool {
    // Eight lanes at a time where AVX runs: eight 1D masses, four 2D or two `Vec3A` ones.
    #[cfg(target_arch = "x86_64")]
    {
        use core::any::TypeId;
        let v = TypeId::of::<V>();
        let wide = [
            TypeId::of::<f32>(),
            TypeId::of::<glam::Vec2>(),
            TypeId::of::<glam::Vec3A>(),
        ];
        if wide.contains(&v) && crate::wide::available() {
            let n = state.len();
            assert!(force.len() >= n && inv_mass.len() >= n && fresh.len() >= n);
            // SAFETY: `V` is the type compared with (the slices reinterpreted as their own
            // type); AVX runs; the rows are as long as the states (checked).
            unsafe {
                return if v == TypeId::of::<f32>() {
                    let state = &mut *(core::ptr::from_mut(state) as *mut [State<f32>]);
                    let force = &*(core::ptr::from_ref(force) as *const [f32]);
                    crate::wide::kick_drift_1d(state, force, inv_mass, fresh, h, half_start)
                } else if v == TypeId::of::<glam::Vec2>() {
                    let state = &mut *(core::ptr::from_mut(state) as *mut [State<glam::Vec2>]);
                    let force = &*(core::ptr::from_ref(force) as *const [glam::Vec2]);
                    crate::wide::kick_drift_2d(state, force, inv_mass, fresh, h, half_start)
                } else {
                    let state = &mut *(core::ptr::from_mut(state) as *mut [State<glam::Vec3A>]);
                    let force = &*(core::ptr::from_ref(force) as *const [glam::Vec3A]);
                    crate::wide::kick_drift_3d(state, force, inv_mass, fresh, h, half_start)
                };
            }
        }
    }
    let rows = force.iter().zip(inv_mass).zip(fresh);
    state
        .iter_mut()
        .zip(rows)
        .fold(true, |ok, (s, ((&f, &w), &fresh))| {
            kick_drift(s, f, w, fresh, h, half_start) & ok
        })
}

#[inline]
fn finite_state<V: Vector>(s: &mut State<V>) -> bool {
    s.position.is_finite() & s.velocity.is_finite()
}

/// `K p` and `D p` for one link: the force on end `a` caused by the displacement `p_b - p_a`
/// (stiffness) — the tangent of the elastic law at the current length.
#[inline]
pub(crate) fn link_stiffness_times<V: Vector>(elastic: &Elastic, delta: V, dp: V) -> V {
    let d = delta.length();
    if d <= 0.0 {
        return V::ZERO;
    }
    let u = delta * (1.0 / d);
    let along = u.dot(dp);
    let t = elastic.tension(d);
    // The tangent stiffness dT/dd, by a central difference: any law works unchanged.
    let e = (d * 1e-3).max(1e-6);
    let dt =
        (elastic.tension(d + e) - elastic.tension((d - e).max(0.0))) / (d + e - (d - e).max(0.0));
    (dp - u * along) * (t / d) + u * (dt * along)
}

/// One backward-Euler step: solve `(M − h D − h² K) Δv = h (F + h K v)` by conjugate gradients,
/// then `v += Δv`, `x += h v`.
fn implicit_euler<V: Vector>(
    masses: &mut crate::model::MassTable<V>,
    links: &crate::model::LinkTable<V>,
    h: f32,
    max_iterations: u32,
    tolerance: f32,
) -> bool {
    let n = masses.len();
    let [r, p, ap, dv] = &mut masses.scratch.cg;
    for v in [&mut *r, &mut *p, &mut *ap, &mut *dv] {
        v.clear();
        v.resize(n, V::ZERO);
    }
    let state = &masses.state;
    let (mass, inv_mass) = (&masses.mass, &masses.inv_mass);
    // y = (M − h D − h² K) x, on mobile masses only (fixed rows are the identity, Δv = 0).
    let apply = |x: &[V], y: &mut [V]| {
        for i in 0..n {
            y[i] = if inv_mass[i] > 0.0 {
                x[i] * mass[i]
            } else {
                x[i]
            };
        }
        for l in 0..links.len() {
            if !links.active[l] {
                continue;
            }
            let [a, b] = links.ends[l].map(|e| e as usize);
            let law = &links.law[l];
            let delta = state[b].position - state[a].position;
            let dx = x[b] - x[a];
            let f =
                link_stiffness_times(&law.elastic, delta, dx) * (h * h) + dx * (h * law.damping);
            if inv_mass[a] > 0.0 {
                y[a] -= f;
            }
            if inv_mass[b] > 0.0 {
                y[b] += f;
            }
        }
    };
    // Right-hand side b = h (F + h K v).
    for (ri, &f) in r.iter_mut().zip(&masses.force) {
        *ri = f * h;
    }
    for l in 0..links.len() {
        if !links.active[l] {
            continue;
        }
        let [a, b] = links.ends[l].map(|e| e as usize);
        let delta = state[b].position - state[a].position;
        let kv = link_stiffness_times(
            &links.law[l].elastic,
            delta,
            state[b].velocity - state[a].velocity,
        );
        r[a] += kv * (h * h);
        r[b] -= kv * (h * h);
    }
    for i in 0..n {
        if inv_mass[i] <= 0.0 {
            r[i] = V::ZERO;
        }
    }
    // Products and sums in f64: as the motion dies out the residuals reach 1e-20 and their
    // squares would underflow f32, making `rr / pap` a division by a subnormal (a state at
    // rest then jumped to 1e15 in one step).
    let dot = |x: &[V], y: &[V]| -> f64 {
        let mut sum = 0.0_f64;
        for (a, b) in x.iter().zip(y) {
            for k in 0..V::DIM {
                sum += f64::from(a.coord(k)) * f64::from(b.coord(k));
            }
        }
        sum
    };
    p.clone_from(r);
    let mut rr = dot(r, r);
    let stop = rr * f64::from(tolerance) * f64::from(tolerance);
    for _ in 0..max_iterations {
        if rr <= stop || rr == 0.0 {
            break;
        }
        apply(p, ap);
        let pap = dot(p, ap);
        if pap <= 0.0 || !pap.is_finite() {
            break;
        }
        let alpha = (rr / pap) as f32;
        for i in 0..n {
            dv[i] += p[i] * alpha;
            r[i] -= ap[i] * alpha;
        }
        let rr_new = dot(r, r);
        let beta = (rr_new / rr) as f32;
        rr = rr_new;
        for i in 0..n {
            p[i] = r[i] + p[i] * beta;
        }
    }
    let mut finite = true;
    for (i, s) in masses.state.iter_mut().enumerate() {
        if masses.inv_mass[i] > 0.0 {
            s.velocity += dv[i];
            s.position += s.velocity * h;
        }
        finite &= finite_state(s);
    }
    finite
}
