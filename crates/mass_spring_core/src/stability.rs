//! The stability predictor: is a model stable under an integrator at its sample rate, by how
//! much, and what to change?
//!
//! The stability of a network is decided by its highest mode (DESIGN.md §2): the largest
//! eigenvalue of `M⁻¹K` (stiffness) and of `M⁻¹D` (damping), linearised at the current state.
//! In algorithmic units the highest mode is a single oscillator of `Ka = h² λ_K` and
//! `Za = h λ_D`, whose stability under each scheme is exact: LeapFrog's recurrence roots,
//! `|1 + hλ|` for explicit Euler, RK4's stability polynomial. Treating the two maxima as one mode
//! is exact for proportional damping and conservative otherwise.
//!
//! The Gershgorin bound (`2 Σ k/m` over a mass's links: "the sum of `Ka` over a mass's links
//! `< 2` is sufficient" for LeapFrog) is the cheap first test; when it is inconclusive, a Lanczos
//! iteration estimates the largest eigenvalues (from below: near the boundary the estimate is
//! slightly optimistic).

use crate::integrator::Integrator;
use crate::model::Model;
use crate::vector::Vector;

/// What the predictor found.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityReport {
    /// `Ka` of the highest stiffness mode, `h² λ_max(M⁻¹K)`.
    pub highest_mode_ka: f32,
    /// `Za` of the highest damping mode, `h λ_max(M⁻¹D)`.
    pub highest_mode_za: f32,
    /// The `Ka` at which the highest mode becomes unstable, at its `Za`, for this integrator.
    pub limit: f32,
    /// True when the highest mode is stable.
    pub stable: bool,
    /// `1 - Ka / limit`: how far below the limit (negative: past it).
    pub margin: f32,
    /// True when the Gershgorin bound alone proved stability (no iteration was needed).
    pub by_gershgorin: bool,
    /// What to change, in words.
    pub advice: String,
}

/// Spectral radius of one step of `integrator` on a single oscillator of `(ka, za)`, from the
/// scheme's exact amplification matrix on `(x, h v)`.
pub fn amplification(integrator: Integrator, ka: f32, za: f32) -> f64 {
    let (re, im) = dominant_eigenvalue(integrator, ka, za);
    re.hypot(im)
}

/// The eigenvalue of largest modulus of one step of `integrator` on a single oscillator of
/// `(ka, za)`, as `(re, im)`: complex, the mode oscillates below the Nyquist frequency; real and
/// negative, it flips sign every step; real and positive, it grows or decays without
/// oscillating.
pub fn dominant_eigenvalue(integrator: Integrator, ka: f32, za: f32) -> (f64, f64) {
    let [[a, b], [c, d]] = step_matrix(integrator, ka, za);
    // Its eigenvalues from trace and determinant.
    let (trace, det) = (a + d, a * d - b * c);
    let disc = trace * trace / 4.0 - det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        let (r1, r2) = (trace / 2.0 + s, trace / 2.0 - s);
        (if r1.abs() >= r2.abs() { r1 } else { r2 }, 0.0)
    } else {
        (trace / 2.0, (-disc).sqrt())
    }
}

/// The scheme's exact one-step matrix on `(x, w = h v)` for a single oscillator of `(ka, za)`:
/// `(x, w) → (a x + b w, c x + d w)` as `[[a, b], [c, d]]`.
pub fn step_matrix(integrator: Integrator, ka: f32, za: f32) -> [[f64; 2]; 2] {
    let (ka, za) = (f64::from(ka), f64::from(za));
    // One step of the scheme applied to the state (x, w = h v), in algorithmic units:
    // the acceleration term is h² a = -Ka x - Za w.
    let step = |x: f64, w: f64| -> (f64, f64) {
        let acc = |x: f64, w: f64| -ka * x - za * w;
        match integrator {
            Integrator::LeapFrog | Integrator::SymplecticEuler => {
                let w1 = w + acc(x, w);
                (x + w1, w1)
            }
            Integrator::ExplicitEuler => (x + w, w + acc(x, w)),
            Integrator::VelocityVerlet => {
                let wh = w + 0.5 * acc(x, w);
                let x1 = x + wh;
                (x1, wh + 0.5 * acc(x1, wh))
            }
            Integrator::Rk4 => {
                let f = |x: f64, w: f64| (w, acc(x, w));
                let k1 = f(x, w);
                let k2 = f(x + 0.5 * k1.0, w + 0.5 * k1.1);
                let k3 = f(x + 0.5 * k2.0, w + 0.5 * k2.1);
                let k4 = f(x + k3.0, w + k3.1);
                (
                    x + (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0) / 6.0,
                    w + (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) / 6.0,
                )
            }
            Integrator::ImplicitEuler { .. } => {
                // (x1, w1) solves x1 = x + w1, w1 = w - Ka x1 - Za w1.
                let det = 1.0 + za + ka;
                let w1 = (w - ka * x) / det;
                (x + w1, w1)
            }
        }
    };
    // Column by column: the images of (1, 0) and (0, 1).
    let (a, c) = step(1.0, 0.0);
    let (b, d) = step(0.0, 1.0);
    [[a, b], [c, d]]
}

/// Transient growth of a single oscillator of `(ka, za)` under `integrator`: the most its
/// energy `(Ka x² + w²) / 2` (algorithmic units, at the state the scheme keeps) can reach over
/// any number of steps, as a multiple of where it started — `sup_n ‖Aⁿ‖²` in the energy norm.
/// 1 for a scheme whose measured energy never rises; LeapFrog's, measured with its staggered
/// velocity, swings by up to `(2 + √Ka) / (2 − √Ka)` within a period although its invariant
/// is conserved (14 at `Ka = 3`, 159 at 3.9). Infinite for an unstable oscillator.
pub fn transient_growth(integrator: Integrator, ka: f32, za: f32) -> f64 {
    if !oscillator_stable(integrator, ka, za) {
        return f64::INFINITY;
    }
    let [[a, b], [c, d]] = step_matrix(integrator, ka, za);
    // In y = (√Ka x, w) the energy is |y|² / 2; a pure damper (Ka = 0) stores none in x.
    let s = f64::from(ka).max(1e-12).sqrt();
    let m = [[a, s * b], [c / s, d]];
    let mul = |p: [[f64; 2]; 2]| {
        [
            [
                m[0][0] * p[0][0] + m[0][1] * p[1][0],
                m[0][0] * p[0][1] + m[0][1] * p[1][1],
            ],
            [
                m[1][0] * p[0][0] + m[1][1] * p[1][0],
                m[1][0] * p[0][1] + m[1][1] * p[1][1],
            ],
        ]
    };
    // Largest singular value squared of a 2×2 matrix.
    let norm2 = |p: [[f64; 2]; 2]| {
        let sum = p.iter().flatten().map(|x| x * x).sum::<f64>();
        let det = p[0][0] * p[1][1] - p[0][1] * p[1][0];
        0.5 * (sum + (sum * sum - 4.0 * det * det).max(0.0).sqrt())
    };
    let mut power = [[1.0, 0.0], [0.0, 1.0]];
    let mut most = 1.0_f64;
    for _ in 0..TRANSIENT_STEPS {
        power = mul(power);
        let n2 = norm2(power);
        most = most.max(n2);
        // Once ‖Aⁿ‖ ≤ 1, every later power is bounded by an earlier one: the supremum is known.
        if n2 <= 1.0 {
            break;
        }
    }
    most
}

/// Steps [`transient_growth`] looks through at most (an undamped mode never decays; over a
/// period its energy has shown its range, and a mode slower than this has `Ka` ≲ 1e-5, where
/// the range is ≈ 1).
const TRANSIENT_STEPS: usize = 4096;

/// How far a model's measured energy may rise above what it was given without anything being
/// wrong: the largest [`transient_growth`] of a mode of the stable model whose highest mode is
/// `(ka, za)` — taken over modes of lower stiffness and damping as well, since the predictor
/// knows only the highest. 1 when the model is unstable (no growth is then legitimate).
pub fn energy_allowance(integrator: Integrator, ka: f32, za: f32) -> f32 {
    if !oscillator_stable(integrator, ka, za) {
        return 1.0;
    }
    const SCALES: [f32; 7] = [1.0, 0.5, 0.25, 0.1, 0.03, 0.01, 0.0];
    let mut most = 1.0_f64;
    for sk in SCALES {
        for sz in SCALES {
            let (k, z) = (ka * sk, za * sz);
            if oscillator_stable(integrator, k, z) {
                most = most.max(transient_growth(integrator, k, z));
            }
        }
    }
    most.min(1e6) as f32
}

/// True when a single oscillator of `(ka, za)` is stable under `integrator`.
pub fn oscillator_stable(integrator: Integrator, ka: f32, za: f32) -> bool {
    // A hair of tolerance: the undamped LeapFrog oscillator sits exactly on |r| = 1.
    amplification(integrator, ka, za) <= 1.0 + 1e-9
}

/// True when every single oscillator with `Ka ≤ ka` and `Za ≤ za` is stable under
/// `integrator`: what a bound on the highest mode proves. For LeapFrog (`Ka + 2 Za < 4`) the
/// corner decides; for the schemes whose damping widens the stable region (explicit Euler,
/// velocity Verlet, RK4), a mode under the bound can be unstable where the bound is not
/// (velocity Verlet: stable at the bound `(7.2, 3.0)`, unstable at the mode `(3.6, 1.5)`).
fn stable_below(integrator: Integrator, ka: f32, za: f32) -> bool {
    const N: u16 = 16;
    let at = |x: f32, i: u16| x * f32::from(i) / f32::from(N);
    (0..=N).all(|i| (0..=N).all(|j| oscillator_stable(integrator, at(ka, i), at(za, j))))
}

/// The largest `Ka` a single oscillator of damping `za` stands under `integrator`
/// (`f32::INFINITY` for implicit Euler; 0 when no stiffness is stable at that damping). The
/// stable set need not start at 0 (explicit Euler and RK4 at high damping): this is its upper end.
pub fn ka_limit(integrator: Integrator, za: f32) -> f32 {
    if let Integrator::ImplicitEuler { .. } = integrator {
        return f32::INFINITY;
    }
    const TOP: f32 = 64.0;
    const SAMPLES: usize = 1024;
    let at = |k: usize| TOP * k as f32 / SAMPLES as f32;
    let Some(last) = (1..=SAMPLES)
        .rev()
        .find(|&k| oscillator_stable(integrator, at(k), za))
    else {
        return 0.0;
    };
    let (mut lo, mut hi) = (at(last), at(last + 1));
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if oscillator_stable(integrator, mid, za) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// A contact that may press on masses (an obstacle, a ground plane): to the predictor, a spring
/// and damper from each mobile mass with a radius in `groups` to a fixed wall — the stiffest such
/// contact of each mass, as if every one were touching.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSpring {
    /// `k`, N/m (with `per_kg`, N/(m·kg): `Ka / h²`).
    pub stiffness: f32,
    /// `z`, N·s/m (with `per_kg`, `Za / h`).
    pub damping: f32,
    /// Stiffness and damping are per kilogram of the touching mass.
    pub per_kg: bool,
    /// The groups of masses it touches.
    pub groups: u32,
}

/// Per mass, the `(k, z)` of its stiffest contact (zero for a mass that touches none).
fn contact_diagonal<V: Vector>(model: &Model<V>, contacts: &[ContactSpring]) -> Vec<(f32, f32)> {
    let m = &model.masses;
    (0..m.len())
        .map(|i| {
            let mut best = (0.0_f32, 0.0_f32);
            if m.inv_mass[i] > 0.0 && m.radius[i] > 0.0 {
                for c in contacts.iter().filter(|c| c.groups & m.groups[i] != 0) {
                    let scale = if c.per_kg { m.mass[i] } else { 1.0 };
                    let (k, z) = (c.stiffness.abs() * scale, c.damping.abs() * scale);
                    if k > best.0 || (k == best.0 && z > best.1) {
                        best = (k, z);
                    }
                }
            }
            best
        })
        .collect()
}

/// The Gershgorin bounds on `λ_max(M⁻¹K)` and `λ_max(M⁻¹D)`: per mobile mass, twice the sum of
/// its links' stiffness (damping) over its mass.
pub fn gershgorin<V: Vector>(model: &Model<V>) -> (f32, f32) {
    gershgorin_with(model, &vec![(0.0, 0.0); model.masses.len()])
}

/// The Gershgorin bounds with a wall spring `diagonal[i]` on each mass (a diagonal term only).
fn gershgorin_with<V: Vector>(model: &Model<V>, diagonal: &[(f32, f32)]) -> (f32, f32) {
    let n = model.masses.len();
    let (mut k, mut z) = (vec![0.0_f32; n], vec![0.0_f32; n]);
    for (l, &[a, b]) in model.links.ends.iter().enumerate() {
        let law = &model.links.law[l];
        let (kl, zl) = (law.stiffness().abs(), law.damping());
        for i in [a as usize, b as usize] {
            k[i] += kl;
            z[i] += zl;
        }
    }
    let mut bound = (0.0_f32, 0.0_f32);
    for i in 0..n {
        let w = model.masses.inv_mass[i];
        if w > 0.0 {
            bound.0 = bound.0.max((2.0 * k[i] + diagonal[i].0) * w);
            bound.1 = bound.1.max((2.0 * z[i] + diagonal[i].1) * w);
        }
    }
    bound
}

/// `y = M^{-1/2} K M^{-1/2} x` (or the damping operator with `damping`), mobile masses only.
fn apply_operator<V: Vector>(
    model: &Model<V>,
    damping: bool,
    scale: &[f32],
    diagonal: &[(f32, f32)],
    x: &[V],
    y: &mut [V],
) {
    let masses = &model.masses;
    y.iter_mut().for_each(|v| *v = V::ZERO);
    for (l, &[a, b]) in model.links.ends.iter().enumerate() {
        let (a, b) = (a as usize, b as usize);
        let law = &model.links.law[l];
        let dx = x[b] * scale[b] - x[a] * scale[a];
        let f = if damping {
            dx * law.damping()
        } else {
            let delta = masses.state[b].position - masses.state[a].position;
            crate::integrator::link_stiffness_times(&law.elastic, delta, dx)
        };
        // (K x)_a = -f (the restoring force on a is +f; K is the negated Jacobian)
        y[a] -= f * scale[a];
        y[b] += f * scale[b];
    }
    // Wall springs: `k_i / m_i` on the diagonal.
    for (i, &(k, z)) in diagonal.iter().enumerate() {
        let c = if damping { z } else { k };
        if c > 0.0 {
            y[i] += x[i] * (c * scale[i] * scale[i]);
        }
    }
}

/// Largest eigenvalue of the symmetric operator by `iterations` Lanczos steps from a fixed
/// pseudo-random start (deterministic), then bisection on the tridiagonal matrix.
fn largest_eigenvalue<V: Vector>(
    model: &Model<V>,
    damping: bool,
    diagonal: &[(f32, f32)],
    iterations: usize,
) -> f32 {
    let n = model.masses.len();
    let mobile: Vec<bool> = model.masses.inv_mass.iter().map(|&w| w > 0.0).collect();
    let scale: Vec<f32> = model.masses.inv_mass.iter().map(|w| w.sqrt()).collect();
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut rand = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    };
    let mut q: Vec<V> = (0..n)
        .map(|i| {
            if mobile[i] {
                V::from_vec3(glam::Vec3::new(rand(), rand(), rand()))
            } else {
                V::ZERO
            }
        })
        .collect();
    let dot =
        |a: &[V], b: &[V]| -> f64 { a.iter().zip(b).map(|(x, y)| f64::from(x.dot(*y))).sum() };
    let norm = dot(&q, &q).sqrt();
    if norm == 0.0 {
        return 0.0;
    }
    q.iter_mut().for_each(|v| *v = *v * (1.0 / norm as f32));
    let mut q_prev = vec![V::ZERO; n];
    let mut w = vec![V::ZERO; n];
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    let mut b_prev = 0.0_f64;
    for _ in 0..iterations.min(3 * n) {
        apply_operator(model, damping, &scale, diagonal, &q, &mut w);
        let a = dot(&w, &q);
        for i in 0..n {
            w[i] = w[i] - q[i] * a as f32 - q_prev[i] * b_prev as f32;
        }
        alpha.push(a);
        let b = dot(&w, &w).sqrt();
        if b < 1e-12 * (a.abs() + 1.0) {
            break;
        }
        beta.push(b);
        for i in 0..n {
            q_prev[i] = q[i];
            q[i] = w[i] * (1.0 / b as f32);
        }
        b_prev = b;
    }
    beta.truncate(alpha.len().saturating_sub(1));
    tridiagonal_max(&alpha, &beta) as f32
}

/// Largest eigenvalue of the symmetric tridiagonal matrix (diagonal `a`, off-diagonal `b`), by
/// bisection on Sturm counts.
fn tridiagonal_max(a: &[f64], b: &[f64]) -> f64 {
    if a.is_empty() {
        return 0.0;
    }
    // Gershgorin interval of T.
    let mut hi = f64::MIN;
    let mut lo = f64::MAX;
    for i in 0..a.len() {
        let r = b.get(i).map_or(0.0, |x| x.abs()) + if i > 0 { b[i - 1].abs() } else { 0.0 };
        hi = hi.max(a[i] + r);
        lo = lo.min(a[i] - r);
    }
    // Number of eigenvalues below x.
    let below = |x: f64| {
        let mut count = 0;
        let mut d = 1.0_f64;
        for i in 0..a.len() {
            let off = if i > 0 { b[i - 1] * b[i - 1] } else { 0.0 };
            d = a[i] - x - if i > 0 { off / d } else { 0.0 };
            if d == 0.0 {
                d = -1e-300;
            }
            if d < 0.0 {
                count += 1;
            }
        }
        count
    };
    let n = a.len();
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if below(mid) >= n {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The highest stiffness and damping modes of `model` at step `h`, `(Ka, Za)` =
/// `(h² λ_max(M⁻¹K), h λ_max(M⁻¹D))`, with the contacts that may press on its masses — by
/// Lanczos iteration, not the Gershgorin bound [`predict`] settles for when that bound is
/// already stable: for telling how far a parameter may go (a tuning panel's stable range).
pub fn highest_modes<V: Vector>(
    model: &Model<V>,
    h: f32,
    contacts: &[ContactSpring],
) -> (f32, f32) {
    let diagonal = contact_diagonal(model, contacts);
    let iterations = 80;
    let lk = largest_eigenvalue(model, false, &diagonal, iterations);
    let lz = largest_eigenvalue(model, true, &diagonal, iterations);
    (h * h * lk.max(0.0), h * lz.max(0.0))
}

/// Predicts the stability of `model` at step `h` under `integrator`.
pub fn predict<V: Vector>(model: &Model<V>, h: f32, integrator: Integrator) -> StabilityReport {
    predict_with_contacts(model, h, integrator, &[])
}

/// [`predict`] with the contacts that may press on the masses: a too-stiff obstacle or ground
/// is then predicted as a too-stiff link is.
pub fn predict_with_contacts<V: Vector>(
    model: &Model<V>,
    h: f32,
    integrator: Integrator,
    contacts: &[ContactSpring],
) -> StabilityReport {
    let diagonal = contact_diagonal(model, contacts);
    let (gk, gz) = gershgorin_with(model, &diagonal);
    let (gka, gza) = (h * h * gk, h * gz);
    let (ka, za, by_gershgorin) = if stable_below(integrator, gka, gza) {
        (gka, gza, true)
    } else {
        let (ka, za) = highest_modes(model, h, contacts);
        (ka, za, false)
    };
    let limit = ka_limit(integrator, za);
    let stable = oscillator_stable(integrator, ka, za);
    let margin = if limit.is_finite() && limit > 0.0 {
        1.0 - ka / limit
    } else if limit == 0.0 {
        -1.0
    } else {
        1.0
    };
    let advice = advise(integrator, ka, za, limit, stable, by_gershgorin);
    StabilityReport {
        highest_mode_ka: ka,
        highest_mode_za: za,
        limit,
        stable,
        margin,
        by_gershgorin,
        advice,
    }
}

fn advise(
    integrator: Integrator,
    ka: f32,
    za: f32,
    limit: f32,
    stable: bool,
    bound: bool,
) -> String {
    let name = integrator.name();
    if stable {
        let how = if bound {
            "Gershgorin bound"
        } else {
            "highest mode"
        };
        return format!(
            "stable under {name}: {how} Ka = {ka:.4} (limit {limit:.4} at Za = {za:.4})"
        );
    }
    // Raising Fe by c scales Ka by 1/c² and Za by 1/c.
    let mut c = 1.0_f32;
    while !oscillator_stable(integrator, ka / (c * c), za / c) && c < 1e6 {
        c *= 1.01;
    }
    let mut text =
        format!("unstable under {name}: the highest mode has Ka = {ka:.4}, Za = {za:.4}");
    if limit > 0.0 {
        text += &format!(
            "; lower the stiffness ×{:.3} (Ka below {limit:.4})",
            limit / ka
        );
    } else {
        text += "; the damping alone is past the limit";
    }
    if za > 0.0 {
        let mut s = 1.0_f32;
        while !oscillator_stable(integrator, ka, za * s) && s > 1e-4 {
            s *= 0.99;
        }
        if s > 1e-4 {
            text += &format!(", or lower the damping ×{s:.3}");
        }
    }
    text + &format!(", or raise Fe ×{c:.3}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The most `(Ka x² + w²) / 2` reaches over `n` steps, as a multiple of its start, over
    /// starts spread round the circle: what [`transient_growth`] must bound and approach.
    fn brute_force_growth(integrator: Integrator, ka: f32, za: f32, n: usize) -> f64 {
        let [[a, b], [c, d]] = step_matrix(integrator, ka, za);
        let k = f64::from(ka);
        let energy = |x: f64, w: f64| 0.5 * (k * x * x + w * w);
        let mut most = 1.0_f64;
        for s in 0..360 {
            let phase = f64::from(s).to_radians();
            let (mut x, mut w) = (phase.cos() / k.sqrt(), phase.sin());
            let start = energy(x, w);
            for _ in 0..n {
                (x, w) = (a * x + b * w, c * x + d * w);
                most = most.max(energy(x, w) / start);
            }
        }
        most
    }

    #[test]
    fn transient_growth_is_what_the_scheme_does() {
        // LeapFrog's staggered energy swings widely near its limit, the other schemes' barely;
        // each bound is reached by some start, to 1 %.
        for (integrator, ka, za) in [
            (Integrator::LeapFrog, 3.0, 0.0),
            (Integrator::LeapFrog, 3.9, 0.0),
            (Integrator::LeapFrog, 0.3, 1.8),
            (Integrator::VelocityVerlet, 3.0, 0.2),
            (Integrator::Rk4, 7.0, 0.5),
            (Integrator::IMPLICIT_EULER, 50.0, 2.0),
        ] {
            let bound = transient_growth(integrator, ka, za);
            let seen = brute_force_growth(integrator, ka, za, 2000);
            assert!(
                seen <= bound * (1.0 + 1e-9) && seen >= 0.99 * bound,
                "{integrator:?} ({ka}, {za}): bound {bound}, seen {seen}"
            );
        }
        // Undamped LeapFrog conserves `(y₁² + y₂² − √Ka y₁ y₂) / 2` in y = (√Ka x, w): its
        // ellipses' squared axes are in the ratio (2 + √Ka) / (2 − √Ka), which whole steps
        // approach as the step angle acos(1 − Ka/2) leaves few points of the orbit unvisited.
        for ka in [1.0_f32, 3.0, 3.9] {
            let r = f64::from(ka).sqrt();
            let axes = (2.0 + r) / (2.0 - r);
            let g = transient_growth(Integrator::LeapFrog, ka, 0.0);
            assert!(g <= axes * (1.0 + 1e-9), "Ka = {ka}: {g} vs {axes}");
            if ka == 3.9 {
                assert!(g > 0.99 * axes, "Ka = {ka}: {g} vs {axes}");
            }
        }
        assert!(transient_growth(Integrator::LeapFrog, 4.1, 0.0).is_infinite());
        assert_eq!(energy_allowance(Integrator::LeapFrog, 4.1, 0.0), 1.0);
    }

    #[test]
    fn a_bound_proves_stability_only_when_every_mode_under_it_is_stable() {
        // Velocity Verlet is stable at (7.2, 3.0) but not at (3.6, 1.5): a Gershgorin bound of
        // (7.2, 3.0) proves nothing. LeapFrog's region is a triangle: its corner decides.
        assert!(oscillator_stable(Integrator::VelocityVerlet, 7.2, 3.0));
        assert!(!oscillator_stable(Integrator::VelocityVerlet, 3.6, 1.5));
        assert!(!stable_below(Integrator::VelocityVerlet, 7.2, 3.0));
        assert!(stable_below(Integrator::LeapFrog, 3.0, 0.4));
        assert!(!stable_below(Integrator::LeapFrog, 3.0, 0.6));
    }

    #[test]
    fn single_oscillator_limits_are_the_known_ones() {
        assert!((ka_limit(Integrator::LeapFrog, 0.0) - 4.0).abs() < 1e-4);
        assert!((ka_limit(Integrator::LeapFrog, 0.5) - 3.0).abs() < 1e-4);
        assert!((ka_limit(Integrator::Rk4, 0.0) - 8.0).abs() < 1e-3);
        assert!((ka_limit(Integrator::ExplicitEuler, 0.2) - 0.2).abs() < 1e-3);
        assert_eq!(ka_limit(Integrator::ExplicitEuler, 0.0), 0.0);
        assert_eq!(
            ka_limit(Integrator::LeapFrog, 2.5),
            0.0,
            "Za > 2: no stiffness is stable"
        );
    }

    #[test]
    fn tridiagonal_maximum() {
        // The path Laplacian of 5 nodes: 2 - 2 cos(5π/6).
        let a = [2.0; 5];
        let b = [-1.0; 4];
        let expected = 2.0 - 2.0 * (5.0 * std::f64::consts::PI / 6.0).cos();
        assert!((tridiagonal_max(&a, &b) - expected).abs() < 1e-9);
    }

    #[test]
    fn a_too_stiff_contact_is_predicted_as_a_too_stiff_link() {
        use crate::{LinkLaw, Model};
        // One 2 kg mass of radius 0.1 hanging from a fixed point on a spring of Ka = 1, over
        // an obstacle of stiffness k_c: the highest mode is exactly (k + k_c) / m.
        let h = 1e-3_f32;
        let mut m = Model::<glam::Vec3>::new();
        let top = m.add_fixed(glam::Vec3::Y).unwrap();
        let bob = m
            .add_particle(2.0, glam::Vec3::ZERO, glam::Vec3::ZERO)
            .unwrap();
        m.masses.radius[bob as usize] = 0.1;
        let k = 1.0 * 2.0 / (h * h);
        m.add_link(top, bob, LinkLaw::spring(k, 1.0)).unwrap();
        let alone = predict(&m, h, Integrator::LeapFrog);
        assert!(alone.stable);
        let contact = |ka: f32| ContactSpring {
            stiffness: ka * 2.0 / (h * h),
            damping: 0.0,
            per_kg: false,
            groups: u32::MAX,
        };
        // Ka 1 + 2.5 = 3.5 < 4: stable, and the mode found is the sum.
        let r = predict_with_contacts(&m, h, Integrator::LeapFrog, &[contact(2.5)]);
        assert!(r.stable, "{r:?}");
        assert!(
            (r.highest_mode_ka - 3.5).abs() < 0.02 || r.by_gershgorin,
            "{r:?}"
        );
        // Ka 1 + 3.5 = 4.5 > 4: unstable, though the link alone is not.
        let r = predict_with_contacts(&m, h, Integrator::LeapFrog, &[contact(3.5)]);
        assert!(!r.stable && (r.highest_mode_ka - 4.5).abs() < 0.02, "{r:?}");
        // Per kilogram: Ka / h² whatever the mass; a contact of other groups does not count.
        let per_kg = ContactSpring {
            stiffness: 3.5 / (h * h),
            damping: 0.0,
            per_kg: true,
            groups: u32::MAX,
        };
        assert!(!predict_with_contacts(&m, h, Integrator::LeapFrog, &[per_kg]).stable);
        let elsewhere = ContactSpring {
            groups: 0,
            ..per_kg
        };
        assert!(predict_with_contacts(&m, h, Integrator::LeapFrog, &[elsewhere]).stable);
        // A point mass (radius 0) touches nothing.
        m.masses.radius[bob as usize] = 0.0;
        assert!(predict_with_contacts(&m, h, Integrator::LeapFrog, &[contact(3.5)]).stable);
    }
}
