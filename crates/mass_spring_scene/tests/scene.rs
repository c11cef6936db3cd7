//! The scene format: the issue's minimal form, every dimension, a round trip, and every error.

use glam::{Vec2, Vec3};
use mass_spring_scene::{SceneFile, parse, to_ron};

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

#[test]
fn the_minimal_form_builds() {
    let scene = parse(MINIMAL, "minimal.ron")
        .unwrap()
        .build::<Vec2>("minimal.ron")
        .unwrap();
    assert_eq!(scene.names, ["left", "bob"]);
    assert_eq!(scene.model.masses.len(), 2);
    assert!(scene.model.masses.is_fixed(0));
    assert_eq!(scene.model.masses.state[1].velocity, Vec2::new(0.0, 0.5));
    assert_eq!(scene.model.masses.radius[1], 0.05);
    let laws = &scene.model.links.law;
    assert_eq!((laws[0].stiffness(), laws[0].damping()), (400.0, 0.2));
    // ka = 0.1 with m = 1 (the mobile end), h = 1e-3: k = 1e5; za = 0.001: z = 1.
    assert!((laws[1].stiffness() - 1e5).abs() < 1.0);
    assert!((laws[1].damping() - 1.0).abs() < 1e-5);
    assert_eq!(laws[0].rest_length(), Some(1.0), "the initial distance");
    assert_eq!(scene.gravity, Some(Vec2::new(0.0, -9.81)));
    assert_eq!(scene.drag, Some(0.01));
    assert_eq!(scene.contacts.unwrap().stiffness, 10000.0);
    assert_eq!(scene.ground.unwrap().damping, 1.0);
}

#[test]
fn one_and_three_dimensions_and_trailing_commas() {
    let one = r#"(dimension: 1, sample_rate: 100.0, masses: [(name: "a", position: (2.5,),),],)"#;
    let s = parse(one, "one.ron")
        .unwrap()
        .build::<f32>("one.ron")
        .unwrap();
    assert_eq!(s.model.masses.state[0].position, 2.5);
    let three = r#"(dimension: 3, sample_rate: 100.0, integrator: "rk4",
        masses: [(name: "a", position: (1, 2, 3)), (name: "b", fixed: true, position: (0.0, 0.0, 0.0))],
        links: [(a: "a", b: "b", ka: 0.2, rest_length: 1.0, break_force: 5.0)])"#;
    let s = parse(three, "three.ron")
        .unwrap()
        .build::<Vec3>("three.ron")
        .unwrap();
    assert_eq!(s.model.masses.state[0].position, Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(s.integrator.name(), "rk4");
    assert_eq!(s.model.links.ruptures.len(), 1);
}

#[test]
fn round_trip_gives_the_same_model() {
    let file = parse(MINIMAL, "minimal.ron").unwrap();
    let text = to_ron(&file);
    let again: SceneFile = parse(&text, "again.ron").unwrap();
    assert_eq!(again, file, "{text}");
    let (a, b) = (
        file.build::<Vec2>("a").unwrap(),
        again.build::<Vec2>("b").unwrap(),
    );
    assert_eq!(a.model.masses.state, b.model.masses.state);
    assert_eq!(a.model.links.law, b.model.links.law);
}

fn error(text: &str) -> String {
    let e = match parse(text, "bad.ron") {
        Err(e) => e,
        Ok(f) => f.build::<Vec2>("bad.ron").unwrap_err(),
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
    let s = file.build::<Vec2>("shapes.ron").unwrap();
    let count = |prefix: &str| s.names.iter().filter(|n| n.starts_with(prefix)).count();
    assert_eq!(count("rope/"), 9);
    assert_eq!(count("flag/"), 12);
    assert_eq!(count("jelly/"), 9);
    assert_eq!(count("sand/"), 25);
    let idx = |n: &str| s.names.iter().position(|x| x == n).unwrap();
    assert!(s.model.masses.is_fixed(idx("rope/0")) && s.model.masses.is_fixed(idx("rope/8")));
    assert!(s.model.masses.is_fixed(idx("flag/0_2")) && !s.model.masses.is_fixed(idx("flag/1_0")));
    assert_eq!(
        s.model.masses.state[idx("rope/4")].position,
        Vec2::new(0.0, 0.0)
    );
    assert_eq!(s.model.masses.radius[idx("sand/24")], 0.1);
    // 1 file link + rope 8 + cloth (17 structural + 12 shear + 10 bend) + lattice (12 + 8).
    assert_eq!(s.model.links.len(), 1 + 8 + 39 + 20);
    // The file's own link reaches into the rope by name.
    let [a, b] = s.model.links.ends[0];
    assert_eq!(
        (s.names[a as usize].as_str(), s.names[b as usize].as_str()),
        ("rope/4", "weight")
    );

    let again = parse(&to_ron(&file), "again.ron").unwrap();
    assert_eq!(again, file, "builders round-trip");

    let cube = r#"(dimension: 3, sample_rate: 1000.0,
        builders: [Lattice(name: "c", origin: (0, 0, 0), counts: [2, 2, 2], spacing: 1.0, span: 1, law: (stiffness: 1.0))])"#;
    let s = parse(cube, "cube.ron")
        .unwrap()
        .build::<Vec3>("cube.ron")
        .unwrap();
    assert_eq!(
        (s.model.masses.len(), s.model.links.len()),
        (8, 28),
        "every pair of a 2×2×2 cube"
    );
}

/// Whether a scene is predicted stable, and stays finite over 1000 steps.
fn runs<V: mass_spring_core::Vector>(file: &SceneFile, name: &str) -> (bool, bool) {
    let par = mass_spring_core::Parallelism::Sequential;
    let mut grid = mass_spring_core::macro_links::ContactGrid::new();
    let mut broken = Vec::new();
    let mut s = file.build::<V>(name).unwrap();
    let stable =
        mass_spring_core::stability::predict(&s.model, 1.0 / s.sample_rate, s.integrator).stable;
    (
        (0..1000).all(|_| s.step(&mut grid, &par, &mut broken).finite),
        stable,
    )
}
