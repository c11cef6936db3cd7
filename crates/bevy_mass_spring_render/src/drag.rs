//! Mouse interaction, as the course notes suggest: pressing the left button on a mass spawns a fixed
//! PMat under the cursor and a spring-damper from it to the mass (an interactive external-force
//! link); the fixed point follows the cursor in the plane through the mass facing the camera,
//! and both go when the button is released. A fixed point is moved directly instead.

use core::marker::PhantomData;

use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_mass_spring_physics::{Link, PMat, PhysicsVector};

/// Marks the cursor's fixed PMat and its link while a mass is dragged.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct DragHandle;

/// How dragging behaves (a resource).
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct DragSettings {
    /// A press grabs the nearest mass drawn within this many pixels of the cursor.
    pub pick_radius_px: f32,
    /// Frequency (Hz) of the grabbed mass alone on the drag spring.
    pub frequency: f32,
    /// Damping ratio of the drag spring.
    pub damping_ratio: f32,
}

impl Default for DragSettings {
    fn default() -> Self {
        DragSettings {
            pick_radius_px: 30.0,
            frequency: 3.0,
            damping_ratio: 0.7,
        }
    }
}

/// Click-and-drag of the masses of world `V`.
pub struct MassSpringDragPlugin<V: PhysicsVector>(PhantomData<fn() -> V>);

impl<V: PhysicsVector> Default for MassSpringDragPlugin<V> {
    fn default() -> Self {
        MassSpringDragPlugin(PhantomData)
    }
}

impl<V: PhysicsVector> Plugin for MassSpringDragPlugin<V> {
    fn build(&self, app: &mut App) {
        app.init_resource::<DragSettings>()
            .init_resource::<Grab<V>>()
            .add_systems(Update, drag::<V>);
    }
}

/// What is held: the mass, and the cursor's fixed point if the mass is mobile.
#[derive(Resource)]
struct Grab<V: PhysicsVector> {
    held: Option<Held>,
    _world: PhantomData<fn() -> V>,
}

impl<V: PhysicsVector> Default for Grab<V> {
    fn default() -> Self {
        Grab {
            held: None,
            _world: PhantomData,
        }
    }
}

#[derive(Clone, Copy)]
struct Held {
    mass: Entity,
    cursor: Option<Entity>,
    /// The plane the cursor moves in: a point and its normal.
    plane: (Vec3, Vec3),
}

/// The cursor as a point of the plane, if the camera and the window can say.
fn cursor_on_plane(
    camera: &Camera,
    transform: &GlobalTransform,
    cursor: Vec2,
    (origin, normal): (Vec3, Vec3),
) -> Option<Vec3> {
    let ray = camera.viewport_to_world(transform, cursor).ok()?;
    let plane = InfinitePlane3d::new(normal);
    let t = ray.intersect_plane(origin, plane)?;
    Some(ray.get_point(t))
}

#[allow(clippy::too_many_arguments)]
fn drag<V: PhysicsVector>(
    mut commands: Commands,
    buttons: Res<ButtonInput<MouseButton>>,
    settings: Res<DragSettings>,
    time: Res<Time>,
    mut grab: ResMut<Grab<V>>,
    window: Query<&Window, With<PrimaryWindow>>,
    cameras: Query<(&Camera, &GlobalTransform)>,
    mut pmats: Query<(Entity, &mut PMat<V>, Has<DragHandle>)>,
) {
    let cursor = window.single().ok().and_then(Window::cursor_position);
    let camera = cameras
        .iter()
        .filter(|(c, _)| c.is_active)
        .max_by_key(|(c, _)| c.order);
    let (Some(cursor), Some((camera, camera_transform))) = (cursor, camera) else {
        return;
    };

    if buttons.just_released(MouseButton::Left)
        && let Some(held) = grab.held.take()
        && let Some(cursor_mass) = held.cursor
    {
        // Despawning the cursor's PMat despawns its link too.
        commands.entity(cursor_mass).try_despawn();
    }

    if buttons.just_pressed(MouseButton::Left) && grab.held.is_none() {
        // The mass drawn nearest to the cursor, within the pick radius.
        let nearest = pmats
            .iter()
            .filter(|(_, _, handle)| !handle)
            .filter_map(|(e, p, _)| {
                let world = p.position.to_vec3();
                let screen = camera.world_to_viewport(camera_transform, world).ok()?;
                Some((screen.distance(cursor), e, world, p.is_fixed()))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let nearest = match nearest {
            Some(n) if n.0 <= settings.pick_radius_px => Some(n),
            Some((d, ..)) => {
                debug!(
                    "mass-spring: no mass within {} px of the cursor {cursor} (nearest {d:.0} px)",
                    settings.pick_radius_px
                );
                None
            }
            None => None,
        };
        if let Some((_, mass, at, fixed)) = nearest {
            debug!("mass-spring: dragging {mass} (fixed: {fixed})");
            let plane = (at, camera_transform.forward().as_vec3());
            let cursor_mass = (!fixed).then(|| {
                let point = commands
                    .spawn((DragHandle, PMat::<V>::fixed(V::from_vec3(at))))
                    .id();
                commands.spawn((
                    DragHandle,
                    Link::spring_damper(point, mass)
                        .frequency(settings.frequency)
                        .damping_ratio(settings.damping_ratio)
                        .rest_length(0.0),
                ));
                point
            });
            grab.held = Some(Held {
                mass,
                cursor: cursor_mass,
                plane,
            });
            // The cursor's PMat exists from the next frame on.
            return;
        }
    }

    let Some(held) = grab.held else {
        return;
    };
    let Some(target) = cursor_on_plane(camera, camera_transform, cursor, held.plane) else {
        return;
    };
    let moved = held.cursor.unwrap_or(held.mass);
    match pmats.get_mut(moved) {
        Ok((_, mut p, _)) => {
            let target = V::from_vec3(target);
            let dt = time.delta_secs();
            // The fixed point's velocity feeds the drag spring's damper.
            let velocity = if dt > 0.0 {
                (target - p.position) * (1.0 / dt)
            } else {
                V::ZERO
            };
            p.position = target;
            p.velocity = velocity;
        }
        // The mass went away while held (a reset, a reload).
        Err(_) => {
            if let Some(cursor_mass) = held.cursor {
                commands.entity(cursor_mass).try_despawn();
            }
            grab.held = None;
        }
    }
}
