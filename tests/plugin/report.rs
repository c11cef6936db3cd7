//! `ModelReport`: over a run, what the model did not need — each fact on a scene built to have
//! it, beside parts that do what they are there for (and are not reported).

use bevy::prelude::*;
use bevy_mass_spring::prelude::*;

use crate::common::{headless_app, run_until, spawn};

/// Finds the finding of `kind`.
fn finding(findings: &[Finding], kind: FindingKind) -> Option<&Finding> {
    findings.iter().find(|f| f.kind == kind)
}

#[test]
fn a_run_reports_what_the_model_did_not_need() {
    let mut app = headless_app::<Vec3>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81).with_groups(0b1))
        .insert_resource(Drag::new(0.01))
        // Far below anything: never touched.
        .insert_resource(Ground::<Vec3>::floor(-100.0, 1e4, 1.0))
        .init_resource::<ModelReport<Vec3>>();
    // A pendulum chain swinging in the plane z = 0, from a fixed top.
    let top = spawn(&mut app, PMat::fixed(Vec3::ZERO));
    let chain: Vec<Entity> = (1..=3)
        .map(|i| {
            let x = Vec3::new(0.5 * i as f32, 0.0, 0.0);
            spawn(&mut app, (PMat::particle(0.1, x), MacroLinkGroups(0b1)))
        })
        .collect();
    let strong = |a, b| Link::spring_damper(a, b).stiffness(500.0).damping(0.1);
    spawn(&mut app, strong(top, chain[0]));
    spawn(&mut app, strong(chain[0], chain[1]));
    // A rupture link that breaks only at 10× its length: the swing never comes near it.
    let rupture = spawn(&mut app, strong(chain[1], chain[2]).break_distance(5.0));
    // A spring a million times weaker beside the strong ones.
    let weak = spawn(&mut app, Link::spring(top, chain[2]).stiffness(1e-4));
    // A contact stop that would act only within 1 cm: the masses stay 0.5 m apart or more.
    let stop = spawn(
        &mut app,
        Link::spring(chain[0], chain[2])
            .stiffness(100.0)
            .active_below(0.01),
    );
    // Out of gravity's groups, with no link and at rest: it never moves.
    let idle = spawn(
        &mut app,
        (
            PMat::particle(1.0, Vec3::new(5.0, 5.0, 0.0)),
            MacroLinkGroups(0b10),
        ),
    );
    run_until(&mut app, 2000);

    let world = app.world();
    let report = world.resource::<ModelReport<Vec3>>();
    let findings = report.findings(world.resource::<MassSpringSolver<Vec3>>());
    assert!(report.steps() >= 2000);

    // Gravity pulls in y, the chain starts along x: the motion stays in z = 0.
    let flat = finding(&findings, FindingKind::LowerDimension).expect("the plane");
    assert_eq!(flat.dimension, Some(2));
    assert!((flat.saving - 1.0 / 3.0).abs() < 1e-9);

    let never = finding(&findings, FindingKind::ConditionalNeverActive).unwrap();
    assert_eq!(never.links, vec![stop]);
    let far = finding(&findings, FindingKind::RuptureFarFromLimit).unwrap();
    assert_eq!(far.links, vec![rupture]);
    let negligible = finding(&findings, FindingKind::NegligibleLinks).unwrap();
    assert_eq!(negligible.links, vec![weak]);
    assert!((negligible.saving - 1.0 / 5.0).abs() < 1e-9);
    let still = finding(&findings, FindingKind::MotionlessMasses).unwrap();
    assert_eq!(still.masses, vec![idle]);
    assert!((still.saving - 1.0 / 5.0).abs() < 1e-9, "of 5 masses");

    // Of the macro-links, only the ground never acted: gravity pulled, drag slowed the swing.
    let idle_macro: Vec<_> = findings
        .iter()
        .filter(|f| f.kind == FindingKind::MacroLinkIdle)
        .map(|f| f.macro_link.unwrap())
        .collect();
    assert_eq!(idle_macro, vec!["ground"]);
    assert_eq!(findings.len(), 6, "{findings:#?}");
}

#[test]
fn what_acts_is_not_reported() {
    // Two particles dropped onto the ground and onto each other, in 3D, swinging off the
    // vertical plane: every part acts.
    let mut app = headless_app::<Vec3>(1000.0, 1);
    app.insert_resource(Gravity::new(Vec3::NEG_Y * 9.81))
        .insert_resource(Ground::<Vec3>::floor(0.0, 1e4, 5.0))
        .insert_resource(Contacts::new(1e4, 5.0))
        .init_resource::<ModelReport<Vec3>>();
    let a = spawn(
        &mut app,
        PMat::particle(0.1, Vec3::new(0.0, 0.2, 0.0))
            .with_radius(0.1)
            .with_velocity(Vec3::new(0.3, 0.0, 0.2)),
    );
    let b = spawn(
        &mut app,
        PMat::particle(0.1, Vec3::new(0.05, 0.6, -0.02)).with_radius(0.1),
    );
    // Stretched 0.3 m past its rest length: 15 N, 60 % of the way to breaking.
    let rupture = Link::spring(a, b).stiffness(50.0).break_force(25.0);
    spawn(&mut app, rupture.rest_length(0.1).tension_only());
    run_until(&mut app, 1500);
    let world = app.world();
    let report = world.resource::<ModelReport<Vec3>>();
    let findings = report.findings(world.resource::<MassSpringSolver<Vec3>>());
    assert!(findings.is_empty(), "{findings:#?}");
}
