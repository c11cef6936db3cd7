//! The audio source without a sound card: the decoder Bevy's audio thread pulls from gives the
//! world's own samples bit for bit, lands commands on a block's first sample, counts its
//! blocks, and leaves the last samples and the masses' positions in the scope.

use bevy::audio::{Decodable, Source};
use bevy_mass_spring_audio::{AudioScope, MassSpringSound, SCOPE_SAMPLES, SoundError};
use mass_spring_core::Integrator;
use mass_spring_core::audio::{AudioWorld, Command, Listen, Signal, string};

/// A plucked 20-mass string at 44.1 kHz, heard at mass 5.
fn world() -> (AudioWorld<f32>, mass_spring_core::audio::AudioControl<f32>) {
    let mut model = string(20, 1e-3, 0.01, 4.41e5, 0.0);
    model.masses.state[3].position += 1e-3;
    let listen = Listen {
        signal: Signal::Displacement { mass: 5, axis: 0 },
        gain: 100.0,
    };
    AudioWorld::new(model, 44_100.0, Integrator::LeapFrog, vec![listen]).unwrap()
}

#[test]
fn the_decoder_gives_the_worlds_samples_and_lands_a_pluck_on_the_next_block() {
    let (mut reference, reference_control) = world();
    let (played, control) = world();
    let sound = MassSpringSound::new(played)
        .unwrap()
        .with_block(100)
        .unwrap();
    let mut decoder = sound.decoder();
    assert_eq!(decoder.sample_rate().get(), 44_100);
    assert_eq!(decoder.channels().get(), 1);
    assert_eq!(decoder.total_duration(), None);
    // 250 samples pulled: blocks 0, 1 and 2 rendered (the third when its first sample is
    // asked for). A pluck sent now lands on block 3's first sample, sample 300.
    let mut heard: Vec<f32> = decoder.by_ref().take(250).collect();
    control.send(Command::Pluck { mass: 10, by: 2e-3 });
    heard.extend(decoder.by_ref().take(350));
    let mut expected = vec![0.0; 600];
    reference.render(&mut expected[..300]);
    reference_control.send(Command::Pluck { mass: 10, by: 2e-3 });
    reference.render(&mut expected[300..]);
    assert_eq!(heard, expected);
    // The pluck changed what is heard from sample 300 on, not before.
    let (mut unplucked, _) = world();
    let mut without = vec![0.0; 600];
    unplucked.render(&mut without);
    assert_eq!(heard[..301], without[..301]);
    assert_ne!(heard[301..], without[301..]);

    let stats = sound.stats();
    assert_eq!((stats.blocks(), stats.samples()), (6, 600));
    assert!(stats.worst_load() > 0.0);
    // A second play of the same asset gets no world: it ends at once.
    assert!(sound.is_taken());
    assert_eq!(sound.decoder().next(), None);
}

#[test]
fn the_scope_holds_the_last_samples_and_the_masses_where_the_block_ended() {
    let (played, _control) = world();
    let (mut reference, _) = world();
    let sound = MassSpringSound::new(played).unwrap();
    let scope = sound.scope();
    let mut decoder = sound.decoder();
    let n = 3 * SCOPE_SAMPLES / 2;
    let heard: Vec<f32> = decoder.by_ref().take(n).collect();
    // Whole blocks of 512 were rendered: the scope is at the end of the last one.
    let rendered = n.div_ceil(512) * 512;
    assert_eq!(scope.written(), rendered as u64);
    let mut all = vec![0.0; rendered];
    reference.render(&mut all);
    assert_eq!(heard[..], all[..n]);
    let mut last = vec![0.0; 1000];
    scope.last_samples(&mut last);
    assert_eq!(last[..], all[rendered - 1000..]);
    let positions = &reference.model().masses.state;
    assert_eq!(scope.masses(), 22);
    for (m, s) in positions.iter().enumerate() {
        assert_eq!(scope.coord(m, 0), s.position, "mass {m}");
    }
    // Before the first sample: zeros.
    let fresh = AudioScope::new(2, 1);
    let mut out = [1.0; 4];
    fresh.last_samples(&mut out);
    assert_eq!(out, [0.0; 4]);
}

#[test]
fn a_world_off_whole_hertz_or_a_block_of_nothing_is_refused() {
    let model = string(4, 1e-3, 0.01, 1e3, 0.0);
    let (off, _) = AudioWorld::new(model, 44_100.5, Integrator::LeapFrog, vec![]).unwrap();
    let error = MassSpringSound::new(off).err().unwrap();
    assert_eq!(error, SoundError::SampleRate(44_100.5));
    assert!(error.to_string().contains("44100.5 Hz"), "{error}");
    let (fine, _) = world();
    assert_eq!(
        MassSpringSound::new(fine).unwrap().with_block(0).err(),
        Some(SoundError::Block)
    );
}
