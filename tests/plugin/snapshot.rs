//! Save and restore: a world saved part way and restored — into a fresh App that spawned the
//! same scene, or into the same App after edits — continues bit for bit as the run that was
//! never interrupted, for every integrator in 1D, 2D and 3D, with rupture and conditional
//! links, contacts, wind with gusts, drag and gravity. Damaged files are refused by name.

use crate::common::*;
use bevy::prelude::*;
use bevy_mass_spring::mass_spring_core::Vector;
use bevy_mass_spring::prelude::*;
use bevy_mass_spring::{SnapshotError, snapshot::SNAPSHOT_VERSION, snapshot::fnv1a};

const FE: f32 = 1000.0;
/// Groups: gravity, wind and contacts act on group 1; the pulled pairs are in group 2 only.
const SCENE: u32 = 1;
const PAIRS: u32 = 2;

/// A point off the xy plane in 3D (so that every coordinate moves).
fn at<V: PhysicsVector>(x: f32, y: f32) -> V {
    V::from_dense(V::Dense::from_vec3(Vec3::new(x, y, 0.25 * x)))
}

/// A point in the xy plane.
fn flat<V: PhysicsVector>(x: f32, y: f32) -> V {
    V::from_dense(V::Dense::from_vec3(Vec3::new(x, y, 0.0)))
}

/// A hanging chain of balls with a tension-only segment, a ball falling onto it (contacts),
/// and two free masses leaving fixed points at 1 m/s on weak rupture springs that break at
/// lengths 1.15 m (step ≈ 150) and 1.45 m (step ≈ 450). Every entity is named when `named`.
fn scene<V: PhysicsVector>(integrator: Integrator, threads: usize, named: bool) -> App {
    let mut app = headless_app::<V>(FE, threads);
    collect_messages::<LinkBroken>(&mut app);
    {
        let mut solver = app.world_mut().resource_mut::<MassSpringSolver<V>>();
        solver.set_integrator(integrator);
    }
    app.insert_resource(Gravity::new(at::<V>(0.0, -9.81)).with_groups(SCENE))
        .insert_resource(Drag {
            coefficient: 0.002,
            groups: SCENE,
        })
        .insert_resource(Contacts {
            groups: SCENE,
            ..Contacts::new(400.0, 0.5)
        })
        .insert_resource(Wind {
            gust: Some(Gust {
                amplitude: 0.5,
                period: 0.13,
            }),
            groups: SCENE,
            ..Wind::constant(at::<V>(2.0, 0.0), 0.01)
        });
    let mut n = 0;
    let mut name = |app: &mut App, e: Entity| {
        if named {
            app.world_mut()
                .entity_mut(e)
                .insert(Name::new(format!("e{n}")));
        }
        n += 1;
        e
    };
    let top = spawn(&mut app, PMat::fixed(at::<V>(0.0, 0.0)));
    let top = name(&mut app, top);
    let mut prev = top;
    for i in 1..=6 {
        let ball =
            PMat::particle(0.05, at::<V>(0.1 * i as f32, -0.05 * i as f32)).with_radius(0.03);
        let ball = spawn(&mut app, (ball, MacroLinkGroups(SCENE)));
        let ball = name(&mut app, ball);
        let link = Link::spring_damper(prev, ball)
            .stiffness(200.0)
            .damping(0.05);
        let link = if i == 3 { link.tension_only() } else { link };
        let link = spawn(&mut app, link);
        name(&mut app, link);
        prev = ball;
    }
    let falling = PMat::particle(0.05, at::<V>(0.35, 0.2)).with_radius(0.04);
    let falling = spawn(&mut app, (falling, MacroLinkGroups(SCENE)));
    name(&mut app, falling);
    for (k, limit) in [1.15, 1.45].into_iter().enumerate() {
        let y = 1.0 + k as f32;
        let anchor = spawn(&mut app, PMat::fixed(flat::<V>(-1.0, y)));
        let anchor = name(&mut app, anchor);
        let free = PMat::particle(1.0, flat::<V>(-2.0, y)).with_velocity(flat::<V>(-1.0, 0.0));
        let free = spawn(&mut app, (free, MacroLinkGroups(PAIRS)));
        let free = name(&mut app, free);
        let link = Link::spring(anchor, free)
            .stiffness(1e-4)
            .break_distance(limit);
        let link = spawn(&mut app, link);
        name(&mut app, link);
    }
    app
}

/// FNV-1a over the solver's dense state (in dense order), link activity and broken flags.
fn dense_hash<V: PhysicsVector>(app: &App) -> u64 {
    let mut bytes = dense_state_bytes::<V>(app, usize::MAX);
    let model = app.world().resource::<MassSpringSolver<V>>().model();
    for (l, active) in model.links.active.iter().enumerate() {
        bytes.push(*active as u8);
        bytes.push(matches!(
            model.links.activity()[l],
            bevy_mass_spring::mass_spring_core::Activity::Broken
        ) as u8);
    }
    fnv1a(&bytes)
}

fn broken_steps(app: &App) -> Vec<u64> {
    collected::<LinkBroken>(app)
        .iter()
        .map(|b| b.step)
        .collect()
}

fn continues_bit_for_bit<V: PhysicsVector>() {
    for integrator in Integrator::ALL {
        let mut reference = scene::<V>(integrator, 1, true);
        run_until(&mut reference, 300);
        let saved_at = steps(&reference);
        let bytes = MassSpringSnapshot::<V>::capture(reference.world_mut())
            .unwrap()
            .to_bytes();
        let before = dense_hash::<V>(&reference);
        run_until(&mut reference, 600);
        let end = steps(&reference);
        assert_ne!(dense_hash::<V>(&reference), before, "the model moves");
        let breaks = broken_steps(&reference);
        assert_eq!(breaks.len(), 2, "{integrator:?}: both pairs break");
        // d = 1 + t exactly (the pairs feel no macro-link; the springs are negligible).
        assert!(
            (149..=152).contains(&breaks[0]),
            "{integrator:?}: {breaks:?}"
        );
        assert!(
            (449..=452).contains(&breaks[1]),
            "{integrator:?}: {breaks:?}"
        );

        // A fresh App spawns the same scene, on two threads, and restores the saved bytes.
        let mut restored = scene::<V>(integrator, 2, true);
        let snapshot = MassSpringSnapshot::<V>::from_bytes(&bytes).unwrap();
        assert_eq!(snapshot.steps(), saved_at);
        snapshot.restore(restored.world_mut()).unwrap();
        assert_eq!(steps(&restored), saved_at);
        assert_eq!(
            dense_hash::<V>(&restored),
            before,
            "{integrator:?}: restored as saved"
        );
        run_until(&mut restored, 600);
        assert_eq!(steps(&restored), end);
        assert_eq!(
            dense_hash::<V>(&restored),
            dense_hash::<V>(&reference),
            "{integrator:?} in {}D: the restored run continues bit for bit",
            V::DIM
        );
        assert_eq!(broken_steps(&restored), vec![breaks[1]], "{integrator:?}");
        let masses = restored
            .world_mut()
            .query::<&PMat<V>>()
            .iter(restored.world())
            .count();
        assert_eq!(masses, 1 + 6 + 1 + 4, "no PMat spawned twice");
    }
}

#[test]
fn a_restored_1d_world_continues_bit_for_bit() {
    continues_bit_for_bit::<f32>();
}

#[test]
fn a_restored_2d_world_continues_bit_for_bit() {
    continues_bit_for_bit::<Vec2>();
}

#[test]
fn a_restored_3d_world_continues_bit_for_bit() {
    continues_bit_for_bit::<Vec3>();
}

#[test]
fn restoring_in_the_same_app_undoes_every_edit() {
    let mut app = scene::<Vec3>(Integrator::LeapFrog, 1, false);
    run_until(&mut app, 200);
    let snapshot = MassSpringSnapshot::<Vec3>::capture(app.world_mut()).unwrap();
    let entities: Vec<Entity> = {
        let solver = app.world().resource::<MassSpringSolver<Vec3>>();
        (0..solver.model().masses.len())
            .map(|i| solver.mass_entity(i).unwrap())
            .collect()
    };
    let mut reference = scene::<Vec3>(Integrator::LeapFrog, 1, false);
    run_until(&mut reference, 200);
    run_until(&mut reference, 500);

    // Edits of every kind, then back to the snapshot.
    run_until(&mut app, 300);
    let world = app.world_mut();
    let link = world
        .query_filtered::<Entity, With<Link>>()
        .iter(world)
        .next()
        .unwrap();
    world.despawn(link);
    world.spawn(PMat::particle(1.0, Vec3::ONE));
    for mut l in world.query::<&mut Link>().iter_mut(world) {
        l.stiffness = Some(Param::Physical(50.0));
    }
    world.remove_resource::<Contacts>();
    world.insert_resource(Gravity::new(Vec3::Y));
    world
        .resource_mut::<MassSpringSolver<Vec3>>()
        .set_substeps(3);
    app.update();
    let restored = snapshot.restore(app.world_mut()).unwrap();
    assert_eq!(
        restored, entities,
        "the same entities, matched without names"
    );
    assert_eq!(steps(&app), snapshot.steps());
    run_until(&mut app, 500);
    assert_eq!(steps(&app), steps(&reference));
    assert_eq!(dense_hash::<Vec3>(&app), dense_hash::<Vec3>(&reference));
    assert!(app.world().contains_resource::<Contacts>());
    assert_eq!(
        app.world().resource::<MassSpringSolver<Vec3>>().substeps(),
        1
    );
    let pmats = app
        .world_mut()
        .query::<&PMat<Vec3>>()
        .iter(app.world())
        .count();
    assert_eq!(pmats, 12, "the PMat spawned after the save is gone");
}

#[test]
fn damaged_or_mismatched_snapshots_are_refused_by_name() {
    let mut app = scene::<Vec2>(Integrator::LeapFrog, 1, true);
    run_until(&mut app, 50);
    let snapshot = MassSpringSnapshot::<Vec2>::capture(app.world_mut()).unwrap();
    let bytes = snapshot.to_bytes();
    // Saved and read back whole through a file.
    let dir = std::env::temp_dir().join(format!("mass-spring-snapshot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("world.snap");
    snapshot.save(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    assert!(
        !dir.join("world.snap.tmp").exists(),
        "the temporary file was renamed"
    );
    assert_eq!(
        MassSpringSnapshot::<Vec2>::load(&path).unwrap().to_bytes(),
        bytes
    );
    std::fs::remove_dir_all(&dir).unwrap();

    let message = |r: Result<MassSpringSnapshot<Vec2>, SnapshotError>| r.unwrap_err().to_string();
    for cut in [0, 7, 20, bytes.len() / 2, bytes.len() - 1] {
        let m = message(MassSpringSnapshot::from_bytes(&bytes[..cut]));
        assert!(m.contains("snapshot"), "{m}");
    }
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 3] ^= 1;
    assert!(message(MassSpringSnapshot::from_bytes(&flipped)).contains("checksum"));
    // Another version or dimension (checksum made right, so the header is what is read).
    let reseal = |mut b: Vec<u8>| {
        b.truncate(b.len() - 8);
        let sum = fnv1a(&b);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    };
    let mut version = bytes.clone();
    version[8..12].copy_from_slice(&99u32.to_le_bytes());
    assert_eq!(
        message(MassSpringSnapshot::from_bytes(&reseal(version))),
        format!("snapshot format version 99, this build reads version {SNAPSHOT_VERSION}")
    );
    let other = MassSpringSnapshot::<Vec3>::from_bytes(&bytes).unwrap_err();
    assert_eq!(
        other.to_string(),
        "a snapshot of a 2D world cannot restore a 3D one"
    );
}
