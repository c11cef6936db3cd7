//! Newton's third law by construction: two free masses and a spring-damper keep their total
//! momentum (to rounding), however they oscillate.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

#[test]
fn two_free_masses_conserve_momentum() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    let a = spawn(
        &mut app,
        PMat::particle(1.0, Vec3::ZERO).with_velocity(Vec3::new(0.5, 1.0, -0.25)),
    );
    let b = spawn(
        &mut app,
        PMat::particle(3.0, Vec3::new(1.0, 0.2, 0.0)).with_velocity(Vec3::new(-1.0, 0.0, 2.0)),
    );
    spawn(
        &mut app,
        Link::spring_damper(a, b).ka(0.2).za(0.02).rest_length(0.6),
    );
    let p0 = Vec3::new(0.5, 1.0, -0.25) * 1.0 + Vec3::new(-1.0, 0.0, 2.0) * 3.0;
    let mut worst = 0.0_f32;
    let mut stretch_seen = 0.0_f32;
    for _ in 0..200 {
        app.update();
        let world = app.world();
        let (pa, pb) = (
            world.get::<PMat<Vec3>>(a).unwrap(),
            world.get::<PMat<Vec3>>(b).unwrap(),
        );
        let p = pa.velocity * pa.mass + pb.velocity * pb.mass;
        worst = worst.max((p - p0).length());
        stretch_seen = stretch_seen.max(((pb.position - pa.position).length() - 0.6).abs());
    }
    assert!(stretch_seen > 0.05, "the spring worked ({stretch_seen})");
    // Each step adds +F and -F: only f32 rounding of the velocities remains.
    assert!(worst < 2e-5 * p0.length(), "momentum drift {worst}");
    let solver = app.world().resource::<MassSpringSolver<Vec3>>();
    assert!((solver.model().momentum().to_vec3() - p0).length() < 2e-5 * p0.length());
}
