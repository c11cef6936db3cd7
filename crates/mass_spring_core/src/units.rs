//! Physical and algorithmic parameters.
//!
//! With `h = 1/Fe` the algorithmic stiffness and damping of a link are `Ka = h² k / m` and
//! `Za = h z / m`; hence `k = Ka m / h²` and `z = Za m / h`. (The course notes print `k = Ka*m*h^2`: that
//! inversion is a typo, and the tests hold this one.) Keeping `Ka`, `Za` constant while changing
//! `Fe` keeps a model's discrete behaviour, which is why links may be given in either unit.

/// Physical stiffness `k` (N/m) from the algorithmic `Ka`, for mass `m` and step `h`.
#[inline]
pub fn stiffness_from_ka(ka: f32, mass: f32, h: f32) -> f32 {
    ka * mass / (h * h)
}

/// Physical damping `z` (N·s/m) from the algorithmic `Za`, for mass `m` and step `h`.
#[inline]
pub fn damping_from_za(za: f32, mass: f32, h: f32) -> f32 {
    za * mass / h
}

/// Algorithmic stiffness `Ka = h² k / m`.
#[inline]
pub fn ka_from_stiffness(stiffness: f32, mass: f32, h: f32) -> f32 {
    h * h * stiffness / mass
}

/// Algorithmic damping `Za = h z / m`.
#[inline]
pub fn za_from_damping(damping: f32, mass: f32, h: f32) -> f32 {
    h * damping / mass
}

/// The `Ka` that makes a mass on a spring to a fixed point oscillate at exactly `frequency` Hz
/// under LeapFrog at sample rate `Fe` (undamped): `Ka = 4 sin²(π f / Fe)`, the inverse of the
/// frequency warping `cos(ω_d h) = 1 - Ka/2`. Reachable up to `f = Fe/2` (`Ka = 4`).
#[inline]
pub fn ka_for_frequency(frequency: f32, sample_rate: f32) -> f32 {
    let s = (core::f32::consts::PI * frequency / sample_rate).sin();
    4.0 * s * s
}

/// The frequency (Hz) LeapFrog gives a mass on a spring of algorithmic stiffness `Ka` at sample
/// rate `Fe`: `f = Fe/(2π) acos(1 - Ka/2)`.
#[inline]
pub fn leapfrog_frequency(ka: f32, sample_rate: f32) -> f32 {
    sample_rate / core::f32::consts::TAU * (1.0 - ka / 2.0).clamp(-1.0, 1.0).acos()
}

/// The `Za` of damping ratio `ζ = z / (2 sqrt(k m))` for a spring of algorithmic stiffness `Ka`:
/// `Za = 2 ζ sqrt(Ka)`.
#[inline]
pub fn za_for_damping_ratio(ratio: f32, ka: f32) -> f32 {
    2.0 * ratio * ka.sqrt()
}

/// The mass a link's algorithmic parameters refer to: the mobile end's, or the lighter one when
/// both ends are mobile (a fixed point has infinite mass). `None` when both ends are fixed.
#[inline]
pub fn reference_mass(mass_a: f32, mass_b: f32) -> Option<f32> {
    let m = mass_a.min(mass_b);
    m.is_finite().then_some(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_invert_each_other() {
        let (m, h) = (2.0_f32, 1.0 / 1000.0);
        let k = stiffness_from_ka(0.1, m, h);
        assert!(
            (k - 200_000.0).abs() / 200_000.0 < 1e-6,
            "k = Ka m / h^2, got {k}"
        );
        assert!((ka_from_stiffness(k, m, h) - 0.1).abs() < 1e-7);
        let z = damping_from_za(0.01, m, h);
        assert!((z - 20.0).abs() < 1e-4, "z = Za m / h, got {z}");
        assert!((za_from_damping(z, m, h) - 0.01).abs() < 1e-8);
    }

    #[test]
    fn frequency_helpers_invert_the_warping() {
        let fe = 1000.0;
        for f in [1.0_f32, 50.0, 200.0, 499.0] {
            let ka = ka_for_frequency(f, fe);
            assert!((leapfrog_frequency(ka, fe) - f).abs() < 1e-3 * f, "{f} Hz");
        }
        assert!((ka_for_frequency(fe / 2.0, fe) - 4.0).abs() < 1e-6);
        // ζ = 1 at Ka = 0.04: Za = 0.4, i.e. z = 2 sqrt(k m).
        assert!((za_for_damping_ratio(1.0, 0.04) - 0.4).abs() < 1e-7);
    }

    #[test]
    fn reference_mass_is_the_mobile_or_lighter_end() {
        assert_eq!(reference_mass(f32::INFINITY, 3.0), Some(3.0));
        assert_eq!(reference_mass(2.0, 3.0), Some(2.0));
        assert_eq!(reference_mass(f32::INFINITY, f32::INFINITY), None);
    }
}
