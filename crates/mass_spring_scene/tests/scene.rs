//! The scene format: the issue's minimal form, every dimension, a round trip, and every error.

use bevy::prelude::*;
use bevy_mass_spring_physics::prelude::*;
use mass_spring_scene::{HeadlessScene, LinkEntry, MassEntry, SceneFile, parse, to_ron};

const MINIMAL: &str = r#"(
    dimension: 2,                 // 1, 2 or 3: every vector in the file has that many numbers
    sample_rate: 1000.0,          // Fe, steps per simulated second
    integrator: "leapfrog",
    masses: [
        (name: "left", fixed: true, position: (0.0, 0.0)),
        (name: "bob", mass: 1.0, position: (1.0, 0.0), velocity: (0.0, 0.5), radius: 0.05),
    ],
    links: [
        // physical units; rest_length defaults to the initial distance
        (a: "left", b: "bob", stiffness: 400.0, damping: 0.2),
        // the same law in algorithmic units (h = 1/Fe, m = mass of the mobile end)
        (a: "left", b: "bob", ka: 0.1, za: 0.001),
    ],
    gravity: (0.0, -9.81),                                   // optional macro-links from here on
    drag: 0.01,
    contacts: (stiffness: 10000.0, damping: 1.0),            // between all masses that have a radius
    ground: (height: 0.0, stiffness: 10000.0, damping: 1.0), // the plane y = height
)"#;

/// The file spawned headless, through the plugin, its tables compiled.
fn compiled<V: PhysicsVector>(text: &str, name: &str) -> HeadlessScene<V> {
    let file = parse(text, name).unwrap();
    let mut scene = HeadlessScene::<V>::new(&file, name, 1).unwrap();
    assert!(
        scene.drain::<ModelError>().is_empty(),
        "the solver took every entity"
    );
    scene
}

#[test]
fn the_minimal_form_spawns_and_compiles() {
    let scene = compiled::<Vec2>(MINIMAL, "minimal.ron");
    let spawned = scene.spawned();
    assert_eq!(spawned.names, ["left", "bob"]);
    let pmat = |i: usize| *scene.world().get::<PMat<Vec2>>(spawned.masses[i]).unwrap();
    assert!(pmat(0).is_fixed());
    assert_eq!(pmat(1).radius, 0.05);
    let model = scene.solver().model();
    assert_eq!(model.masses.len(), 2);
    let laws = &model.links.law();
    assert_eq!((laws[0].stiffness(), laws[0].damping()), (400.0, 0.2));
    // ka = 0.1 with m = 1 (the mobile end), h = 1e-3: k = 1e5; za = 0.001: z = 1.
    assert!((laws[1].stiffness() - 1e5).abs() < 1.0);
    assert!((laws[1].damping() - 1.0).abs() < 1e-5);
    assert_eq!(laws[0].rest_length(), Some(1.0), "the initial distance");
    let world = scene.world();
    assert_eq!(
        world.resource::<Gravity<Vec2>>().acceleration,
        Vec2::new(0.0, -9.81)
    );
    assert_eq!(world.resource::<Drag>().coefficient, 0.01);
    assert_eq!(world.resource::<Contacts>().stiffness, 10000.0);
    assert_eq!(world.resource::<Ground<Vec2>>().damping, 1.0);
    assert_eq!(world.resource::<MassSpringClock>().sample_rate, 1000.0);
}

#[test]
fn one_and_three_dimensions_and_trailing_commas() {
    let one = r#"(dimension: 1, sample_rate: 100.0, masses: [(name: "a", position: (2.5,),),],)"#;
    let s = compiled::<f32>(one, "one.ron");
    let mut s = s;
    s.run(10);
    let pmat = s.world().get::<PMat<f32>>(s.spawned().masses[0]).unwrap();
    assert_eq!(
        (pmat.position, pmat.velocity),
        (2.5, 0.0),
        "no force, no motion"
    );
    let three = r#"(dimension: 3, sample_rate: 100.0, integrator: "rk4",
        masses: [(name: "a", position: (1, 2, 3)), (name: "b", fixed: true, position: (0.0, 0.0, 0.0))],
        links: [(a: "a", b: "b", ka: 0.2, rest_length: 1.0, break_force: 5.0)])"#;
    let s = compiled::<Vec3>(three, "three.ron");
    let b = s.world().get::<PMat<Vec3>>(s.spawned().masses[1]).unwrap();
    assert_eq!(b.position, Vec3::ZERO);
    assert_eq!(s.solver().integrator().name(), "rk4");
    assert_eq!(s.solver().model().links.ruptures().len(), 1);
}

#[test]
fn substeps_run_the_file_at_a_multiple_of_its_rate() {
    let at = |fe: f32, substeps: u32| {
        format!(
            r#"(dimension: 1, sample_rate: {fe:?}, substeps: {substeps},
            masses: [(name: "wall", fixed: true, position: (0.0)), (name: "bob", position: (1.2))],
            links: [(a: "wall", b: "bob", ka: 0.3, za: 0.01, rest_length: 1.0)])"#
        )
    };
    let run = |text: String, steps: u32| {
        let file = parse(&text, "sub.ron").unwrap();
        let mut s = HeadlessScene::<f32>::new(&file, "sub.ron", 1).unwrap();
        s.run(steps);
        (
            s.solver().h(),
            s.states()
                .map(|st| st.unwrap().position.to_bits())
                .collect::<Vec<_>>(),
        )
    };
    // h = (1/Fe)/4 and 1/(4 Fe) are the same f32 (a power-of-two ratio; with 3 they differ in
    // the last bit of h, and the runs by that rounding).
    let (h4, four) = run(at(1000.0, 4), 100);
    let (h, fine) = run(at(4000.0, 1), 400);
    assert_eq!(h4, h);
    // ka is held at the world's own rate: the same discrete model, to the bit.
    assert_eq!(four, fine);
}

#[test]
fn round_trip_gives_the_same_components() {
    let file = parse(MINIMAL, "minimal.ron").unwrap();
    let text = to_ron(&file);
    let again: SceneFile = parse(&text, "again.ron").unwrap();
    assert_eq!(again, file, "{text}");
}

/// Every law, parameter unit, condition and rupture a `Link` can hold, and the masses' groups:
/// components → scene file (RON text) → components gives them back unchanged.
#[test]
fn components_round_trip_through_a_scene_file_for_every_variant() {
    use bevy_mass_spring_physics::{Condition, Link, OnBreak, Param, Response, Rupture};
    let (a, b) = (
        Entity::from_raw_u32(1).unwrap(),
        Entity::from_raw_u32(2).unwrap(),
    );
    let base = Link::spring(a, b);
    let links = [
        base.stiffness(400.0),
        base.ka(0.1).za(0.01),
        Link::damper(a, b).damping(0.5),
        base.frequency(12.0).damping_ratio(0.3),
        base.stiffness(10.0).power(1.5).rest_length(0.4),
        base.stiffness(10.0).piecewise(0.1, 50.0),
        Link::attractor(a, b, -2.0, 0.05).damping(0.1),
        base.stiffness(10.0).active_below(0.3),
        base.stiffness(10.0).active_above(0.3),
        base.stiffness(10.0).tension_only(),
        base.stiffness(10.0).break_distance(1.5),
        base.stiffness(10.0).break_force(20.0).despawn_on_break(),
        Link {
            rupture: Some(Rupture {
                break_distance: Some(2.0),
                break_force: Some(3.0),
                on_break: OnBreak::Deactivate,
            }),
            ..base.za(0.2)
        },
    ];
    // Each variant really is a different component.
    let kinds: std::collections::HashSet<String> = links
        .iter()
        .map(|l| {
            format!(
                "{:?}{:?}{:?}",
                l.response,
                l.condition,
                l.rupture.map(|r| r.on_break)
            )
        })
        .collect();
    assert!(kinds.len() >= 9, "{kinds:?}");
    assert!(
        links
            .iter()
            .any(|l| matches!(l.stiffness, Some(Param::Frequency(_))))
    );
    assert!(
        links
            .iter()
            .any(|l| matches!(l.response, Response::Attractor { .. }))
    );
    assert!(links.iter().any(|l| l.condition == Condition::TensionOnly));

    let pmats = [
        (PMat::fixed(Vec2::ZERO), None),
        (
            PMat::particle(2.0, Vec2::new(1.0, 0.5))
                .with_velocity(Vec2::Y)
                .with_radius(0.1),
            Some(MacroLinkGroups(0b101)),
        ),
    ];
    let file = SceneFile {
        dimension: 2,
        sample_rate: 1000.0,
        integrator: "leapfrog".into(),
        substeps: 1,
        masses: pmats
            .iter()
            .zip(["a", "b"])
            .map(|((p, g), name)| MassEntry::from_pmat(name, p, *g))
            .collect(),
        links: links
            .iter()
            .map(|l| LinkEntry::from_link(l, "a", "b"))
            .collect(),
        ..SceneFile::new(2, 1000.0)
    };
    let text = to_ron(&file);
    let again = parse(&text, "again.ron").unwrap();
    assert_eq!(again, file, "{text}");
    for ((p, g), entry) in pmats.iter().zip(&again.masses) {
        assert_eq!(entry.pmat::<Vec2>(), *p);
        assert_eq!(entry.groups, g.map(|g| g.0));
    }
    for (link, entry) in links.iter().zip(&again.links) {
        assert_eq!(entry.link(a, b), *link, "{entry:?}");
    }
    // And the file validates, spawns, and the plugin takes every link.
    let mut scene = HeadlessScene::<Vec2>::new(&again, "again.ron", 1).unwrap();
    scene.run(1);
    assert!(scene.drain::<ModelError>().is_empty());
    assert_eq!(scene.solver().model().links.len(), links.len());
}

#[test]
fn wind_friction_planes_and_groups_reach_the_world() {
    let text = r#"(dimension: 2, sample_rate: 1000.0,
        masses: [(name: "a", position: (0.0, 1.0), groups: 2)],
        gravity: (0.0, -9.81), gravity_groups: 1,
        drag: 0.2, drag_groups: 3,
        wind: (velocity: (3.0, 0.0), coefficient: 0.5, gust: (amplitude: 0.2, period: 2.0), groups: 2),
        contacts: (stiffness: 100.0, groups: 4),
        ground: (height: -1.0, stiffness: 1e4, damping: 10.0, friction: 0.4,
                 planes: [(normal: (1.0, 0.0), offset: -2.0)], groups: 6),
    )"#;
    let mut s = compiled::<Vec2>(text, "world.ron");
    s.run(1);
    let w = s.world();
    let g = w.resource::<Gravity<Vec2>>();
    assert_eq!((g.acceleration, g.groups), (Vec2::new(0.0, -9.81), 1));
    assert_eq!(
        *w.resource::<Drag>(),
        Drag {
            coefficient: 0.2,
            groups: 3
        }
    );
    let wind = w.resource::<Wind<Vec2>>();
    assert_eq!(
        (wind.velocity, wind.coefficient, wind.groups),
        (Vec2::new(3.0, 0.0), 0.5, 2)
    );
    assert_eq!(wind.gust.unwrap().period, 2.0);
    assert_eq!(w.resource::<Contacts>().groups, 4);
    let ground = w.resource::<Ground<Vec2>>();
    assert_eq!(
        (ground.friction, ground.groups, ground.planes.len()),
        (0.4, 6, 2)
    );
    assert_eq!(ground.planes[1].normal, Vec2::X);
    let a = s.spawned().masses[0];
    assert_eq!(w.get::<MacroLinkGroups>(a), Some(&MacroLinkGroups(2)));
    // Group 2 feels the wind and not gravity: after one LeapFrog step (half-step start),
    // v = (h/2) c (w − 0) / m along x only.
    let v = w.get::<PMat<Vec2>>(a).unwrap().velocity;
    assert_eq!(v.y, 0.0);
    assert!(v.x > 0.0);
}

fn error(text: &str) -> String {
    let e = match parse(text, "bad.ron") {
        Err(e) => e,
        Ok(f) => match f.validate::<Vec2>("bad.ron") {
            Err(e) => e,
            Ok(_) => panic!("{text} validated"),
        },
    };
    e.to_string()
}

#[test]
fn every_error_names_the_file_and_where() {
    let head =
        r#"(dimension: 2, sample_rate: 1000.0, masses: [(name: "a", position: (0.0, 0.0)), "#;
    let cases: [(String, &str); 11] = [
        (
            "(dimension: 2, sample_rate: 1000.0,\n  masses: [ (name: \"a\" position: (0, 0)) ])"
                .into(),
            "bad.ron:2:",
        ),
        (
            format!(
                "{head}(name: \"b\", position: (1.0, 0.0))], links: [(a: \"a\", b: \"c\", stiffness: 1.0)])"
            ),
            "no mass named \"c\"",
        ),
        (
            format!(
                "{head}(name: \"b\", position: (1.0, 0.0))], links: [(a: \"a\", b: \"a\", stiffness: 1.0)])"
            ),
            "to itself",
        ),
        (
            format!("{head}(name: \"b\", mass: 0.0, position: (1.0, 0.0))])"),
            "mass \"b\" (#1): mass 0",
        ),
        (
            format!("{head}(name: \"b\", mass: -2.0, position: (1.0, 0.0))])"),
            "mass -2",
        ),
        (
            format!("{head}(name: \"b\", mass: NaN, position: (1.0, 0.0))])"),
            "mass NaN",
        ),
        (
            format!("{head}(name: \"b\", position: (inf, 0.0))])"),
            "not finite",
        ),
        (
            format!("{head}(name: \"b\", position: (1.0, 0.0, 0.0))])"),
            "3 numbers for a 2D scene",
        ),
        (
            "(dimension: 2, sample_rate: 1000.0, integrator: \"verlet\")".into(),
            "unknown integrator \"verlet\"",
        ),
        (
            "(dimension: 2, sample_rate: 1000.0, gravty: (0.0, 1.0))".into(),
            "bad.ron:1:",
        ),
        (
            format!("{head}(name: \"a\", position: (1.0, 0.0))])"),
            "used twice",
        ),
    ];
    for (text, expected) in cases {
        let message = error(&text);
        assert!(message.starts_with("bad.ron"), "{message}");
        assert!(
            message.contains(expected),
            "expected {expected:?} in: {message}"
        );
    }
}

#[test]
fn every_scene_in_assets_loads_and_runs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let name = path.display().to_string();
        let file = parse(&std::fs::read_to_string(&path).unwrap(), &name).unwrap();
        let (finite, stable) = match file.dimension {
            1 => runs::<f32>(&file, &name),
            2 => runs::<Vec2>(&file, &name),
            _ => runs::<Vec3>(&file, &name),
        };
        assert!(finite && stable, "{name}");
        count += 1;
    }
    // rope (1D, 2D, 3D), flag, jelly.
    assert!(count >= 5, "{count}");
}

#[test]
fn builders_expand_to_named_masses_and_links() {
    let text = r#"(
        dimension: 2,
        sample_rate: 1000.0,
        masses: [(name: "weight", position: (0.0, -0.5))],
        links: [(a: "rope/4", b: "weight", stiffness: 50.0)],
        builders: [
            Rope(name: "rope", from: (-1.0, 0.0), to: (1.0, 0.0), segments: 8, law: (ka: 0.004, za: 0.0004)),
            Cloth(name: "flag", origin: (0.0, 2.0), across: (0.1, 0.0), down: (0.0, -0.1), columns: 4, rows: 3,
                  pin: Left, law: (stiffness: 100.0), shear: (stiffness: 20.0), bend: (stiffness: 5.0)),
            Lattice(name: "jelly", origin: (3.0, 0.0), counts: [3, 3], spacing: 0.1, law: (stiffness: 10.0)),
            ParticleBox(name: "sand", min: (5.0, 0.0), max: (6.0, 1.0), radius: 0.1),
        ],
    )"#;
    let file = parse(text, "shapes.ron").unwrap();
    let s = compiled::<Vec2>(text, "shapes.ron");
    let names = &s.spawned().names;
    let count = |prefix: &str| names.iter().filter(|n| n.starts_with(prefix)).count();
    assert_eq!(count("rope/"), 9);
    assert_eq!(count("flag/"), 12);
    assert_eq!(count("jelly/"), 9);
    assert_eq!(count("sand/"), 25);
    let entity = |n: &str| s.spawned().masses[names.iter().position(|x| x == n).unwrap()];
    let pmat = |n: &str| *s.world().get::<PMat<Vec2>>(entity(n)).unwrap();
    assert!(pmat("rope/0").is_fixed() && pmat("rope/8").is_fixed());
    assert!(pmat("flag/0_2").is_fixed() && !pmat("flag/1_0").is_fixed());
    assert_eq!(pmat("rope/4").position, Vec2::new(0.0, 0.0));
    assert_eq!(pmat("sand/24").radius, 0.1);
    // 1 file link + rope 8 + cloth (17 structural + 12 shear + 10 bend) + lattice (12 + 8).
    assert_eq!(s.spawned().links.len(), 1 + 8 + 39 + 20);
    assert_eq!(s.solver().model().links.len(), 1 + 8 + 39 + 20);
    // The file's own link reaches into the rope by name.
    let first = s.world().get::<Link>(s.spawned().links[0]).unwrap();
    assert_eq!((first.a, first.b), (entity("rope/4"), entity("weight")));

    let again = parse(&to_ron(&file), "again.ron").unwrap();
    assert_eq!(again, file, "builders round-trip");

    let cube = r#"(dimension: 3, sample_rate: 1000.0,
        builders: [Lattice(name: "c", origin: (0, 0, 0), counts: [2, 2, 2], spacing: 1.0, span: 1, law: (stiffness: 1.0))])"#;
    let s = compiled::<Vec3>(cube, "cube.ron");
    assert_eq!(
        (s.spawned().masses.len(), s.spawned().links.len()),
        (8, 28),
        "every pair of a 2×2×2 cube"
    );
}

/// Whether a scene, run through the plugin, is predicted stable and stays finite (no divergence)
/// over 1000 steps.
fn runs<V: bevy_mass_spring_physics::PhysicsVector>(file: &SceneFile, name: &str) -> (bool, bool) {
    let mut s = mass_spring_scene::HeadlessScene::<V>::new(file, name, 1).unwrap();
    let ran = s.run(1000);
    let diverged = s.drain::<bevy_mass_spring_physics::SimulationDiverged>();
    let stable = s.solver().stability().unwrap().stable;
    let finite = s
        .states()
        .all(|st| st.is_some_and(|st| st.position.is_finite()));
    (ran == 1000 && diverged.is_empty() && finite, stable)
}

#[test]
fn a_builder_spawns_from_code_with_its_masses_by_index() {
    use mass_spring_scene::{Builder, Coords, LawEntry, Pin};
    let (columns, rows) = (6, 4);
    let cloth = Builder::Cloth {
        name: "sheet".into(),
        origin: Coords(vec![0.0, 2.0, 0.0]),
        across: Coords(vec![0.1, 0.0, 0.0]),
        down: Coords(vec![0.0, -0.1, 0.0]),
        columns,
        rows,
        mass: Some(0.5),
        radius: None,
        pin: Pin::Top,
        law: LawEntry {
            stiffness: Some(100.0),
            break_stretch: Some(0.05),
            ..default()
        },
        shear: None,
        bend: None,
    };
    let mut world = World::new();
    let sheet = cloth.spawn::<Vec3>(&mut world.commands(), ()).unwrap();
    world.flush();
    assert_eq!(sheet.masses.len(), (columns * rows) as usize);
    // Structural links only: (columns − 1) rows + (rows − 1) columns.
    assert_eq!(
        sheet.links.len(),
        ((columns - 1) * rows + (rows - 1) * columns) as usize
    );
    let (i, j) = (4_usize, 2_usize);
    let e = sheet.masses[j * columns as usize + i];
    assert_eq!(sheet.mass("sheet/4_2"), Some(e));
    let pmat = world.get::<PMat<Vec3>>(e).unwrap();
    assert!((pmat.position - Vec3::new(0.4, 1.8, 0.0)).length() < 1e-6);
    assert_eq!(pmat.mass, 0.5);
    // break_stretch: each link breaks past 1.05 × its own initial length (0.1 here).
    let first = world.get::<Link>(sheet.links[0]).unwrap();
    let rupture = first.rupture.unwrap();
    assert!(
        (rupture.break_distance.unwrap() - 0.105).abs() < 1e-6,
        "{rupture:?}"
    );
    assert!(
        world.get::<PMat<Vec3>>(sheet.masses[3]).unwrap().is_fixed(),
        "top row pinned"
    );
    // A builder whose coordinates do not fit the dimension is refused, nothing spawned.
    let mut world = World::new();
    let before = world.entities().len();
    let err = cloth.spawn::<Vec2>(&mut world.commands(), ()).unwrap_err();
    world.flush();
    assert!(
        err.to_string().contains("3 numbers for a 2D scene"),
        "{err}"
    );
    assert_eq!(world.entities().len(), before);
}

/// The lattice lists its links as a pass over every pair of cells would (the order the links
/// get their indices in), for a 3D lattice with a span of 2.
#[test]
fn a_lattice_links_every_pair_within_its_span_in_pair_order() {
    use mass_spring_scene::{Builder, Coords, LawEntry};
    let (nx, ny, nz, span) = (4_i64, 3_i64, 2_i64, 2_i64);
    let lattice = Builder::Lattice {
        name: "l".into(),
        origin: Coords(vec![0.0, 0.0, 0.0]),
        counts: vec![nx as u32, ny as u32, nz as u32],
        spacing: 0.1,
        span: span as u32,
        mass: None,
        law: LawEntry {
            stiffness: Some(1.0),
            ..default()
        },
    };
    let (_, links) = lattice.expand();
    let cells: Vec<[i64; 3]> = (0..nz)
        .flat_map(|k| (0..ny).flat_map(move |j| (0..nx).map(move |i| [i, j, k])))
        .collect();
    let name = |p: [i64; 3]| format!("l/{}_{}_{}", p[0], p[1], p[2]);
    let mut expected = Vec::new();
    for p in &cells {
        for q in &cells {
            let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
            let chebyshev = d.iter().map(|v| v.abs()).max().unwrap();
            if (d[2], d[1], d[0]) > (0, 0, 0) && chebyshev <= span {
                expected.push((name(*p), name(*q)));
            }
        }
    }
    let got: Vec<(String, String)> = links.into_iter().map(|l| (l.a, l.b)).collect();
    assert_eq!(got, expected);
}

#[test]
fn obstacles_in_a_file_become_components_that_hold_masses() {
    // The issue's form, in 3D: a ball resting on a sphere sinks by m g / k.
    let text = r#"(dimension: 3, sample_rate: 1000.0,
        masses: [(name: "ball", mass: 0.5, position: (0.0, 1.62, 0.0), radius: 0.1)],
        gravity: (0.0, -9.81, 0.0), drag: 0.5,
        obstacles: [
            (shape: Sphere(radius: 0.5), position: (0.0, 1.0, 0.0), stiffness: 1e4,
             damping: 5.0, friction: 0.3),
            (name: "wall", shape: Box(half_extents: (0.1, 2.0, 2.0)), position: (3.0, 0.0, 0.0),
             rotation: (0.0, 0.0, 0.3826834, 0.9238795), ka: 0.1, za: 0.01, groups: 2),
            (shape: Capsule(radius: 0.2, half_height: 0.5), position: (-3.0, 0.0, 0.0), stiffness: 1e3),
            (shape: Plane(normal: (0.0, 1.0, 0.0)), position: (0.0, -5.0, 0.0), stiffness: 1e3),
        ],
    )"#;
    let mut s = compiled::<Vec3>(text, "obstacles.ron");
    let spawned = s.spawned().clone();
    assert_eq!(spawned.obstacles.len(), 4);
    let w = s.world();
    let wall = spawned.obstacles[1];
    assert_eq!(w.get::<Name>(wall).unwrap().as_str(), "wall");
    assert_eq!(
        w.get::<Name>(spawned.obstacles[0]).unwrap().as_str(),
        "obstacle/0"
    );
    let o = w.get::<Obstacle>(wall).unwrap();
    assert_eq!(
        (o.stiffness, o.damping, o.groups),
        (Param::Algorithmic(0.1), Param::Algorithmic(0.01), 2)
    );
    let t = w.get::<Transform>(wall).unwrap();
    assert!((t.rotation.to_axis_angle().1 - core::f32::consts::FRAC_PI_4).abs() < 1e-5);
    let sphere = w.get::<Obstacle>(spawned.obstacles[0]).unwrap();
    assert_eq!(sphere.shape, Shape::Sphere { radius: 0.5 });
    assert_eq!(sphere.friction, 0.3);
    s.run(5000);
    let y = s.states().next().unwrap().unwrap().position.y;
    let expected = 1.0 + 0.5 + 0.1 - 0.5 * 9.81 / 1e4;
    assert!((y - expected).abs() < 1e-5, "{y} vs {expected}");
}

#[test]
fn obstacles_in_2d_and_1d_files() {
    // 2D: a box turned by an angle in radians; 1D: a plane only.
    let two = r#"(dimension: 2, sample_rate: 1000.0,
        masses: [(name: "a", position: (0.0, 0.3), radius: 0.05)],
        gravity: (0.0, -9.81), drag: 1.0,
        obstacles: [(shape: Box(half_extents: (1.0, 0.1)), rotation: 0.0, stiffness: 1e4, damping: 10.0)],
    )"#;
    let mut s = compiled::<Vec2>(two, "two.ron");
    s.run(3000);
    let y = s.states().next().unwrap().unwrap().position.y;
    assert!((y - (0.15 - 9.81 / 1e4)).abs() < 1e-5, "{y}");
    let one = r#"(dimension: 1, sample_rate: 1000.0,
        masses: [(name: "a", position: (1.0), radius: 0.05)],
        gravity: (-9.81), drag: 1.0,
        obstacles: [(shape: Plane(normal: (1.0)), position: (0.5), stiffness: 1e4, damping: 10.0)],
    )"#;
    let mut s = compiled::<f32>(one, "one.ron");
    s.run(6000);
    let x = s.states().next().unwrap().unwrap().position;
    assert!((x - (0.55 - 9.81 / 1e4)).abs() < 1e-5, "{x}");
}

#[test]
fn bad_obstacles_are_named_in_the_error() {
    let obstacle = |o: &str| format!("(dimension: 2, sample_rate: 1000.0, obstacles: [{o}])");
    let cases = [
        (
            "(shape: Sphere(radius: -1.0), stiffness: 1.0)",
            "obstacle #0 radius = -1",
        ),
        ("(shape: Sphere(radius: 1.0))", "no stiffness"),
        (
            "(shape: Sphere(radius: 1.0), stiffness: 1.0, za: 0.1)",
            "not both kinds",
        ),
        (
            "(shape: Box(half_extents: (1.0, 2.0, 3.0)), stiffness: 1.0)",
            "half_extents: 3 numbers",
        ),
        (
            "(shape: Plane(normal: (0.0, 0.0)), stiffness: 1.0)",
            "the normal is zero",
        ),
        (
            "(shape: Sphere(radius: 1.0), stiffness: 1.0, rotation: (0.0, 0.0, 0.0, 1.0))",
            "an angle in radians",
        ),
        (
            "(name: \"lid\", shape: Sphere(radius: 1.0), stiffness: 1.0, friction: -0.5)",
            "obstacle \"lid\" (#0) friction",
        ),
        ("(shape: Cone(radius: 1.0), stiffness: 1.0)", "bad.ron:1:"),
    ];
    for (o, expected) in cases {
        let message = error(&obstacle(o));
        assert!(
            message.contains(expected),
            "expected {expected:?} in: {message}"
        );
    }
    // 1D: planes only.
    let one = "(dimension: 1, sample_rate: 1000.0, obstacles: [(shape: Sphere(radius: 1.0), stiffness: 1.0)])";
    let e = parse(one, "one.ron")
        .unwrap()
        .validate::<f32>("one.ron")
        .err()
        .unwrap();
    assert!(e.to_string().contains("planes only"), "{e}");
}

#[test]
fn a_scene_too_large_is_refused_before_it_is_built_naming_the_builder() {
    // Each would take from gigabytes to more memory than exists; each is refused at once,
    // before a single mass is made.
    let law = "law: (stiffness: 10.0)";
    for (builder, count) in [
        (
            format!(
                "Rope(name: \"long\", from: (0.0, 0.0), to: (1.0, 0.0), segments: 4000000000, {law})"
            ),
            "4000000001 masses",
        ),
        (
            format!(
                "Lattice(name: \"long\", origin: (0.0, 0.0), counts: [5000, 5000], spacing: 0.1, {law})"
            ),
            "25000000 masses",
        ),
        (
            "ParticleBox(name: \"long\", min: (0.0, 0.0), max: (1.0, 1.0), radius: 1e-12)".into(),
            "masses",
        ),
        (
            format!(
                "Cloth(name: \"long\", origin: (0.0, 0.0), across: (0.1, 0.0), down: (0.0, -0.1), \
                 columns: 4000, rows: 4000, {law}, shear: (stiffness: 1.0), bend: (stiffness: 1.0))"
            ),
            "96000000 links",
        ),
    ] {
        let text = format!(
            "(dimension: 2, sample_rate: 1000.0, masses: [], links: [], builders: [{builder}])"
        );
        let e = error(&text);
        assert!(
            e.starts_with("bad.ron: builder #0 (\"long\") brings the scene to")
                && e.contains(count)
                && e.contains("a scene holds at most"),
            "{e}"
        );
    }
    // The limits themselves: 2^24 masses, 2^26 links.
    assert_eq!(mass_spring_scene::MAX_MASSES, 16_777_216);
    assert_eq!(mass_spring_scene::MAX_LINKS, 67_108_864);
}
