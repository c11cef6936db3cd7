//! A large link mesh is filled in chunks on Bevy's compute pool (its own test binary, so that
//! the pool it sets up with two threads is the one the App uses): every link, across the chunk
//! boundaries, holds its own two ends and its colour.

use std::time::Duration;

use bevy::mesh::VertexAttributeValues;
use bevy::prelude::*;
use bevy::tasks::{ComputeTaskPool, TaskPoolBuilder};
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_physics::prelude::*;
use bevy_mass_spring_render::LinksMesh;
use bevy_mass_spring_render::prelude::*;

fn app() -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        MassSpringPlugin2d::default(),
        MassSpringRenderPlugin::<Vec2>::default(),
    ))
    .init_asset::<Mesh>()
    .init_asset::<ColorMaterial>()
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        15_625,
    )));
    app
}

#[test]
fn a_large_link_mesh_filled_in_parallel_chunks_matches_the_links() {
    // Two compute threads, so that 100k links are filled in chunks on the pool.
    ComputeTaskPool::get_or_init(|| TaskPoolBuilder::new().num_threads(2).build());
    let mut app = app();
    assert_eq!(ComputeTaskPool::get().thread_num(), 2);
    app.insert_resource(MassSpringStyle {
        interpolate: false,
        ..default()
    });
    // A chain along x, every link stretched by 10 % (rest 1.0, spacing 1.1), all masses fixed.
    let n = 100_001;
    let ids: Vec<Entity> = (0..n)
        .map(|i| {
            app.world_mut()
                .spawn(PMat::fixed(Vec2::new(1.1 * i as f32, 0.0)))
                .id()
        })
        .collect();
    for pair in ids.windows(2) {
        app.world_mut()
            .spawn(Link::spring(pair[0], pair[1]).ka(0.1).rest_length(1.0));
    }
    for _ in 0..3 {
        app.update();
    }
    let world = app.world_mut();
    let handle = world
        .query_filtered::<&Mesh2d, With<LinksMesh<Vec2>>>()
        .single(world)
        .unwrap()
        .0
        .clone();
    let mesh = world.resource::<Assets<Mesh>>().get(&handle).unwrap();
    let positions = mesh
        .attribute(Mesh::ATTRIBUTE_POSITION)
        .unwrap()
        .as_float3()
        .unwrap();
    let Some(VertexAttributeValues::Float32x4(colors)) = mesh.attribute(Mesh::ATTRIBUTE_COLOR)
    else {
        panic!("no colours");
    };
    assert_eq!(positions.len(), 2 * (n - 1));
    let stretched = MassSpringStyle::default()
        .stretched_color
        .to_linear()
        .to_f32_array();
    // Every link, across the chunk boundaries, holds its own two ends and the full stretched
    // colour (10 % > the 5 % scale).
    let solver = world.resource::<MassSpringSolver<Vec2>>();
    for l in 0..n - 1 {
        let [a, b] = solver.model().links.ends()[l];
        let (pa, pb) = (1.1 * a as f32, 1.1 * b as f32);
        assert_eq!(positions[2 * l], [pa, 0.0, 0.0], "link {l}");
        assert_eq!(positions[2 * l + 1], [pb, 0.0, 0.0], "link {l}");
        assert_eq!(colors[2 * l], stretched, "link {l}");
        assert_eq!(colors[2 * l + 1], stretched, "link {l}");
    }
}
