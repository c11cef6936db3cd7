//! A sound no device plays is stepped by the game in time: through the plugin in a headless
//! App, `Fe · Δt` samples a frame.

use std::time::Duration;

use bevy::audio::AudioPlugin;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_mass_spring_audio::{MassSpringAudioPlugin, MassSpringSound, SilentFallback, SoundOutput};
use mass_spring_core::Integrator;
use mass_spring_core::audio::{AudioWorld, Listen, Signal, string};

#[test]
fn a_sound_stepped_silently_renders_the_samples_its_frames_last() {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        AudioPlugin::default(),
        MassSpringAudioPlugin,
    ))
    .insert_resource(SilentFallback::now())
    // 1/64 s a frame: 689.0625 samples at 44.1 kHz.
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_micros(
        15_625,
    )));
    let model = string(10, 1e-3, 0.01, 1e4, 0.0);
    let listen = Listen {
        signal: Signal::Displacement { mass: 3, axis: 0 },
        gain: 1.0,
    };
    let (world, _control) =
        AudioWorld::new(model, 44_100.0, Integrator::LeapFrog, vec![listen]).unwrap();
    let sound = MassSpringSound::new(world).unwrap();
    let (stats, scope) = (sound.stats(), sound.scope());
    let handle = app
        .world_mut()
        .resource_mut::<Assets<MassSpringSound>>()
        .add(sound);
    let player = app.world_mut().spawn(AudioPlayer(handle)).id();
    for _ in 0..11 {
        app.update();
    }
    assert_eq!(
        app.world().get::<SoundOutput>(player),
        Some(&SoundOutput::Silent)
    );
    // Whole frames of 1/64 s: 689.0625 samples each, exact in f64. What the frames lasted is
    // pulled (the fraction owed), in whole blocks of 512.
    let elapsed = app.world().resource::<Time>().elapsed_secs_f64();
    let frames = (elapsed * 64.0).round();
    assert!(frames >= 10.0, "{elapsed} s");
    let pulled = (frames * 689.0625).floor() as u64;
    let rendered = pulled.div_ceil(512) * 512;
    assert_eq!(stats.blocks(), rendered / 512);
    assert_eq!(stats.samples(), rendered);
    assert_eq!(scope.written(), rendered);
}
