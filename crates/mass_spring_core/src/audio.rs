//! Audio-rate worlds: a model stepped at the audio rate (`Fe` = 44.1 or 48 kHz), one step a
//! sample, in blocks — what an audio callback asks for — with listening points summed into the
//! block's samples. Nothing here allocates, locks or touches Bevy while rendering, so a block can
//! run on the audio thread: the game talks to the world through an [`AudioControl`] (a channel:
//! sending never blocks and the audio thread only polls it), and every command takes effect at
//! the first sample of the next block — sample-accurately, whatever the block size.

use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};

use crate::integrator::Integrator;
use crate::law::{Elastic, LinkLaw};
use crate::model::Model;
use crate::parallel::Parallelism;
use crate::vector::Vector;

/// What a listening point hears.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Signal {
    /// A mass's displacement from where it was when the world was made, along `axis`.
    Displacement {
        /// The mass's index in the model.
        mass: u32,
        /// 0, 1 or 2.
        axis: usize,
    },
    /// A mass's velocity along `axis`.
    Velocity {
        /// The mass's index in the model.
        mass: u32,
        /// 0, 1 or 2.
        axis: usize,
    },
    /// The force a link applies to its end `a`, along `axis`.
    LinkForce {
        /// The link's index in the model.
        link: u32,
        /// 0, 1 or 2.
        axis: usize,
    },
}

/// A listening point: a signal times a gain, summed with the others into each sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Listen {
    /// What it hears.
    pub signal: Signal,
    /// Its gain.
    pub gain: f32,
}

/// What the game asks of the world; applied at the first sample of the next block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command<V> {
    /// Displaces a mass by this much (a pluck: released from there at its velocity).
    Pluck {
        /// The mass.
        mass: u32,
        /// Its displacement.
        by: V,
    },
    /// Gives a mass an impulse (a strike): its velocity changes by `impulse / m`.
    Strike {
        /// The mass.
        mass: u32,
        /// N·s.
        impulse: V,
    },
    /// Drives a mass with a constant force from now on (a bow, a drag); zero stops it.
    Drive {
        /// The mass.
        mass: u32,
        /// N.
        force: V,
    },
    /// Scales the stiffness and the damping of every link from their values when the world
    /// was made (`Ka` and `Za` change; `Fe` stays): the tension of a string, its damping.
    Scale {
        /// Factor of every stiffness.
        stiffness: f32,
        /// Factor of every damping.
        damping: f32,
    },
}

/// The game's side of an audio world: cloneable, sendable, never blocks.
#[derive(Clone, Debug)]
pub struct AudioControl<V> {
    sender: Sender<Command<V>>,
}

impl<V> AudioControl<V> {
    /// Queues `command` for the next block; false if the world is gone.
    pub fn send(&self, command: Command<V>) -> bool {
        self.sender.send(command).is_ok()
    }
}

/// Why a world cannot be made.
#[derive(Clone, Debug, PartialEq)]
pub enum AudioError {
    /// The sample rate is not a positive number.
    SampleRate(f32),
    /// A listening point names a mass or link the model does not have, or an axis past its
    /// dimension.
    Listen(usize),
}

impl std::fmt::Display for AudioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AudioError::SampleRate(fe) => write!(f, "sample rate {fe}: must be > 0"),
            AudioError::Listen(i) => write!(
                f,
                "listening point #{i}: no such mass or link, or an axis past the dimension"
            ),
        }
    }
}

impl std::error::Error for AudioError {}

/// A model stepped at the audio rate in blocks.
pub struct AudioWorld<V: Vector> {
    model: Model<V>,
    integrator: Integrator,
    sample_rate: f32,
    h: f32,
    listens: Vec<Listen>,
    /// Where each mass was when the world was made (displacements are measured from there).
    rest: Vec<V>,
    /// The laws the world was made with (what `Scale` scales).
    laws: Vec<LinkLaw>,
    /// Driven masses and their forces.
    drives: Vec<(u32, V)>,
    commands: Receiver<Command<V>>,
    steps: u64,
    diverged: bool,
}

impl<V: Vector> AudioWorld<V> {
    /// A world of `model` at `sample_rate` Hz under `integrator`, heard at `listens`; and the
    /// control the game keeps.
    pub fn new(
        model: Model<V>,
        sample_rate: f32,
        integrator: Integrator,
        listens: Vec<Listen>,
    ) -> Result<(Self, AudioControl<V>), AudioError> {
        if !(sample_rate.is_finite() && sample_rate > 0.0) {
            return Err(AudioError::SampleRate(sample_rate));
        }
        for (i, l) in listens.iter().enumerate() {
            let ok = match l.signal {
                Signal::Displacement { mass, axis } | Signal::Velocity { mass, axis } => {
                    (mass as usize) < model.masses.len() && axis < V::DIM
                }
                Signal::LinkForce { link, axis } => {
                    (link as usize) < model.links.len() && axis < V::DIM
                }
            };
            if !ok {
                return Err(AudioError::Listen(i));
            }
        }
        let (sender, commands) = channel();
        let rest = model.masses.state.iter().map(|s| s.position).collect();
        let laws = model.links.law().to_vec();
        let world = AudioWorld {
            model,
            integrator,
            sample_rate,
            h: 1.0 / sample_rate,
            listens,
            rest,
            laws,
            drives: Vec::new(),
            commands,
            steps: 0,
            diverged: false,
        };
        Ok((world, AudioControl { sender }))
    }

    /// The model as it is now.
    pub fn model(&self) -> &Model<V> {
        &self.model
    }

    /// The audio rate `Fe`, Hz.
    pub fn sample_rate(&self) -> f32 {
        self.sample_rate
    }

    /// Where each mass was when the world was made (displacements are measured from there).
    pub fn rest_positions(&self) -> &[V] {
        &self.rest
    }

    /// Samples rendered.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// True once the state became non-finite: the world then renders silence.
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// Applies the commands sent since the last block.
    fn take_commands(&mut self) {
        loop {
            match self.commands.try_recv() {
                Ok(command) => self.apply(command),
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => return,
            }
        }
    }

    fn apply(&mut self, command: Command<V>) {
        let masses = &self.model.masses;
        let mobile = |mass: u32| (mass as usize) < masses.len() && !masses.is_fixed(mass as usize);
        match command {
            Command::Pluck { mass, by } if mobile(mass) && by.is_finite() => {
                self.model.masses.state[mass as usize].position += by;
            }
            Command::Strike { mass, impulse } if mobile(mass) && impulse.is_finite() => {
                let w = self.model.masses.inv_mass[mass as usize];
                self.model.masses.state[mass as usize].velocity += impulse * w;
            }
            Command::Drive { mass, force } if mobile(mass) && force.is_finite() => {
                self.drives.retain(|d| d.0 != mass);
                if force.length_squared() > 0.0 {
                    self.drives.push((mass, force));
                }
            }
            Command::Scale { stiffness, damping }
                if stiffness.is_finite()
                    && stiffness >= 0.0
                    && damping.is_finite()
                    && damping >= 0.0 =>
            {
                for (l, law) in self.laws.iter().enumerate() {
                    self.model
                        .links
                        .set_law(l, scaled(*law, stiffness, damping));
                }
            }
            // Out of range or not finite: ignored, never passed to the state.
            _ => {}
        }
    }

    /// Renders `out.len()` samples: one step each, the sum of the listening points after it.
    pub fn render(&mut self, out: &mut [f32]) {
        self.take_commands();
        let par = Parallelism::Sequential;
        for sample in out.iter_mut() {
            if self.diverged {
                *sample = 0.0;
                continue;
            }
            let mut finite = true;
            for pass in 0..self.integrator.passes() {
                self.model.clear_forces(&par);
                for &(mass, force) in &self.drives {
                    self.model.masses.force[mass as usize] += force;
                }
                self.model.distribute_link_forces(&par);
                finite &= self
                    .integrator
                    .integrate_pass(&mut self.model, pass, self.h, &par);
            }
            self.steps += 1;
            self.diverged = !finite;
            *sample = if finite { self.listened() } else { 0.0 };
        }
    }

    /// Renders `samples` samples and writes them to `path` as a WAV at the world's rate (which
    /// must be a whole number of Hz): offline rendering of what the world would play.
    pub fn render_wav(
        &mut self,
        path: &std::path::Path,
        samples: usize,
        format: crate::wav::WavFormat,
    ) -> Result<crate::wav::Written, String> {
        let fe = self.sample_rate;
        let rate = crate::wav::whole_hertz(fe)
            .ok_or_else(|| format!("sample rate {fe} Hz: a WAV holds a whole number of Hz"))?;
        let mut out = vec![0.0; samples];
        self.render(&mut out);
        crate::wav::write_wav(path, rate, &out, format)
    }

    /// The sum of the listening points now.
    fn listened(&self) -> f32 {
        let state = &self.model.masses.state;
        self.listens
            .iter()
            .map(|l| {
                let value = match l.signal {
                    Signal::Displacement { mass, axis } => {
                        let m = mass as usize;
                        (state[m].position - self.rest[m]).coord(axis)
                    }
                    Signal::Velocity { mass, axis } => state[mass as usize].velocity.coord(axis),
                    Signal::LinkForce { link, axis } => {
                        self.model.link_force(link as usize).coord(axis)
                    }
                };
                l.gain * value
            })
            .sum()
    }
}

/// `law` with its stiffness and damping scaled.
fn scaled(law: LinkLaw, stiffness: f32, damping: f32) -> LinkLaw {
    let elastic = match law.elastic {
        Elastic::Hooke {
            stiffness: k,
            rest_length,
        } => Elastic::Hooke {
            stiffness: k * stiffness,
            rest_length,
        },
        Elastic::Power {
            stiffness: k,
            exponent,
            rest_length,
        } => Elastic::Power {
            stiffness: k * stiffness,
            exponent,
            rest_length,
        },
        Elastic::Piecewise {
            stiffness: k,
            stiffness_beyond,
            knee,
            rest_length,
        } => Elastic::Piecewise {
            stiffness: k * stiffness,
            stiffness_beyond: stiffness_beyond * stiffness,
            knee,
            rest_length,
        },
        Elastic::Attractor {
            strength,
            limit_distance,
        } => Elastic::Attractor {
            strength: strength * stiffness,
            limit_distance,
        },
        Elastic::None => Elastic::None,
    };
    LinkLaw {
        elastic,
        damping: law.damping * damping,
    }
}

/// A fixed–fixed string of `n` mobile masses of `mass` kg, `spacing` apart along x, each link
/// `k` N/m and `z` N·s/m (in 1D: longitudinal; the classic audio-rate string of the
/// mass-interaction tools).
pub fn string(n: usize, mass: f32, spacing: f32, k: f32, z: f32) -> Model<f32> {
    let mut m = Model::new();
    let mut previous = m.add_fixed(0.0).expect("finite");
    for i in 1..=n {
        let x = i as f32 * spacing;
        let p = m.add_particle(mass, x, 0.0).expect("a valid mass");
        m.add_link(previous, p, LinkLaw::spring_damper(k, z, spacing))
            .expect("valid ends");
        previous = p;
    }
    let end = m.add_fixed((n + 1) as f32 * spacing).expect("finite");
    m.add_link(previous, end, LinkLaw::spring_damper(k, z, spacing))
        .expect("valid ends");
    m
}

/// A square membrane of `n × n` mobile masses in the plane, its edge fixed, each mass linked
/// to its four neighbours (`k` N/m, `z` N·s/m), moving across the plane (its third coordinate).
pub fn membrane(n: usize, mass: f32, spacing: f32, k: f32, z: f32) -> Model<glam::Vec3A> {
    use glam::Vec3A;
    let side = n + 2;
    let mut m = Model::new();
    let mut index = vec![0u32; side * side];
    for j in 0..side {
        for i in 0..side {
            let x = Vec3A::new(i as f32 * spacing, j as f32 * spacing, 0.0);
            let edge = i == 0 || j == 0 || i == side - 1 || j == side - 1;
            index[j * side + i] = if edge {
                m.add_fixed(x).expect("finite")
            } else {
                m.add_particle(mass, x, Vec3A::ZERO).expect("a valid mass")
            };
        }
    }
    for j in 0..side {
        for i in 0..side {
            let here = index[j * side + i];
            let law = LinkLaw::spring_damper(k, z, spacing);
            if i + 1 < side && j > 0 && j + 1 < side {
                m.add_link(here, index[j * side + i + 1], law)
                    .expect("valid ends");
            }
            if j + 1 < side && i > 0 && i + 1 < side {
                m.add_link(here, index[(j + 1) * side + i], law)
                    .expect("valid ends");
            }
        }
    }
    m
}

/// A square drum skin of `n × n` mobile masses of `mass` kg inside a fixed rim, as a scalar
/// field: each mass's one coordinate is its displacement across the skin, and each of the four
/// neighbours pulls it through a spring of `k` N/m and rest length 0 (with a damper `z`): the
/// discrete wave equation, whose modes `(p, q)` ring under LeapFrog at
/// `cos(ω h) = 1 − 2 Ka (sin²(pπ/(2(n+1))) + sin²(qπ/(2(n+1))))`. Masses are row by row,
/// the rim's fixed points first (`(n+2)² − n²` of them), then the skin's.
pub fn drum(n: usize, mass: f32, k: f32, z: f32) -> Model<f32> {
    let side = n + 2;
    let mut m = Model::new();
    let rim = |i: usize, j: usize| i == 0 || j == 0 || i == side - 1 || j == side - 1;
    let mut index = vec![0u32; side * side];
    for j in 0..side {
        for i in 0..side {
            if rim(i, j) {
                index[j * side + i] = m.add_fixed(0.0).expect("finite");
            }
        }
    }
    for j in 1..side - 1 {
        for i in 1..side - 1 {
            index[j * side + i] = m.add_particle(mass, 0.0, 0.0).expect("a valid mass");
        }
    }
    let law = LinkLaw::spring_damper(k, z, 0.0);
    for j in 0..side {
        for i in 0..side {
            let here = index[j * side + i];
            if i + 1 < side && !(rim(i, j) && rim(i + 1, j)) {
                m.add_link(here, index[j * side + i + 1], law)
                    .expect("valid ends");
            }
            if j + 1 < side && !(rim(i, j) && rim(i, j + 1)) {
                m.add_link(here, index[(j + 1) * side + i], law)
                    .expect("valid ends");
            }
        }
    }
    m
}

/// The index in a [`drum`] of `n × n` of the skin's mass in column `i`, row `j` (from 0).
pub fn drum_mass(n: usize, i: usize, j: usize) -> u32 {
    let side = n + 2;
    (side * side - n * n + j * n + i) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listen_middle(n: usize) -> Vec<Listen> {
        vec![Listen {
            signal: Signal::Displacement {
                mass: (n / 2) as u32 + 1,
                axis: 0,
            },
            gain: 1.0,
        }]
    }

    /// Blocks of any size render the samples one long block renders, bit for bit, and a
    /// command lands on the first sample of the block after it was sent.
    #[test]
    fn blocks_of_any_size_give_the_same_samples_and_commands_land_on_a_block_start() {
        let n = 20;
        let make = || {
            let model = string(n, 1e-3, 0.01, 2000.0, 1e-4);
            AudioWorld::new(model, 44100.0, Integrator::LeapFrog, listen_middle(n)).unwrap()
        };
        let pluck = Command::Pluck {
            mass: 5,
            by: 1e-3f32,
        };
        // Reference: 256 silent samples, then the pluck, then 4096 samples.
        let (mut one, control) = make();
        let mut silent = vec![0.0; 256];
        one.render(&mut silent);
        assert!(silent.iter().all(|&s| s == 0.0), "at rest: silence");
        control.send(pluck);
        let mut whole = vec![0.0; 4096];
        one.render(&mut whole);
        for block in [1usize, 64, 100, 512] {
            let (mut world, control) = make();
            let mut out = vec![0.0; 256 + 4096];
            let (before, after) = out.split_at_mut(256);
            for chunk in before.chunks_mut(block.min(256)) {
                world.render(chunk);
            }
            control.send(pluck);
            for chunk in after.chunks_mut(block) {
                world.render(chunk);
            }
            assert!(out[..256].iter().all(|&s| s == 0.0));
            assert_eq!(&out[256..], &whole[..], "block {block}");
        }
        // The pluck moved mass 5 by 1 mm at sample 256: it reaches the listened mass (11)
        // later, and the string rings.
        let peak = whole.iter().fold(0.0f32, |a, s| a.max(s.abs()));
        assert!(peak > 1e-5 && peak < 1e-3, "{peak}");
    }

    #[test]
    fn a_strike_gives_the_impulse_and_a_drive_the_work() {
        // One free 2 kg mass, no link: a strike of 0.4 N·s gives it 0.2 m/s; a drive of 1 N
        // then accelerates it by 0.5 m/s² (LeapFrog is exact for a constant force).
        let mut model = Model::<f32>::new();
        model.add_particle(2.0, 0.0, 0.0).unwrap();
        let listens = vec![Listen {
            signal: Signal::Velocity { mass: 0, axis: 0 },
            gain: 1.0,
        }];
        let (mut world, control) =
            AudioWorld::new(model, 1000.0, Integrator::LeapFrog, listens).unwrap();
        control.send(Command::Strike {
            mass: 0,
            impulse: 0.4,
        });
        let mut out = vec![0.0; 10];
        world.render(&mut out);
        assert!(out.iter().all(|&v| (v - 0.2).abs() < 1e-7), "{out:?}");
        control.send(Command::Drive {
            mass: 0,
            force: 1.0,
        });
        world.render(&mut out);
        assert!((out[9] - (0.2 + 0.5 * 10.0 * 1e-3)).abs() < 1e-6, "{out:?}");
        // Bad commands are ignored, never passed to the state.
        control.send(Command::Drive {
            mass: 0,
            force: f32::NAN,
        });
        control.send(Command::Strike {
            mass: 7,
            impulse: 1.0,
        });
        control.send(Command::Drive {
            mass: 0,
            force: 0.0,
        });
        world.render(&mut out);
        assert!(out.iter().all(|&v| (v - out[0]).abs() < 1e-7), "{out:?}");
    }

    #[test]
    fn scaling_the_tension_moves_the_pitch_by_its_square_root() {
        // One mass between two walls: ω² = 2k/m. Four times the stiffness, twice the pitch:
        // counted as upward zero crossings of the displacement over one second.
        let (k, m) = (1000.0f32, 1e-3f32);
        let crossings = |scale: f32| {
            let model = string(1, m, 0.01, k, 0.0);
            let listens = listen_middle(0);
            let (mut world, control) =
                AudioWorld::new(model, 48000.0, Integrator::LeapFrog, listens).unwrap();
            control.send(Command::Scale {
                stiffness: scale,
                damping: 1.0,
            });
            control.send(Command::Pluck { mass: 1, by: 1e-4 });
            let mut out = vec![0.0; 48000];
            world.render(&mut out);
            out.windows(2).filter(|w| w[0] < 0.0 && w[1] >= 0.0).count() as f32
        };
        let f = (2.0 * k / m).sqrt() / (2.0 * std::f32::consts::PI);
        let (low, high) = (crossings(1.0), crossings(4.0));
        assert!((low - f).abs() <= 1.0, "{low} against {f}");
        assert!((high - 2.0 * f).abs() <= 1.0, "{high} against {}", 2.0 * f);
    }

    #[test]
    fn a_struck_drum_rings_at_the_modes_leapfrog_predicts() {
        // Modes (p, q) of the n × n skin: λ = 4 sin²(pπ/2(n+1)) + 4 sin²(qπ/2(n+1)), and
        // cos(ω h) = 1 − Ka λ / 2 under LeapFrog. Struck off-centre (every mode sounds), heard
        // off-centre too: (1,1), (1,2) = (2,1), (2,2), (1,3) and (3,3) within 0.05 %.
        let (n, ka, rate) = (12, 0.05_f64, 44_100.0_f64);
        let k = (ka * rate * rate) as f32 * 1e-3;
        let (mut world, control) = AudioWorld::new(
            drum(n, 1e-3, k, 0.0),
            rate as f32,
            Integrator::LeapFrog,
            vec![Listen {
                signal: Signal::Displacement {
                    mass: drum_mass(n, 2, 3),
                    axis: 0,
                },
                gain: 1.0,
            }],
        )
        .unwrap();
        assert_eq!(world.model().masses.len(), 14 * 14);
        assert_eq!(world.model().links.len(), 2 * 12 * 13);
        control.send(Command::Strike {
            mass: drum_mass(n, 4, 1),
            impulse: 1e-5,
        });
        let mut x = vec![0.0; 44_100];
        world.render(&mut x);
        let s = |p: usize| (p as f64 * std::f64::consts::PI / (2.0 * (n as f64 + 1.0))).sin();
        for (p, q) in [(1, 1), (1, 2), (2, 2), (1, 3), (3, 3)] {
            let lambda = 4.0 * (s(p).powi(2) + s(q).powi(2));
            let predicted = (1.0 - ka * lambda / 2.0).acos() * rate / std::f64::consts::TAU;
            let measured = crate::spectrum::peak_near(&x, rate, predicted, 3.0);
            assert!(
                (measured / predicted - 1.0).abs() < 5e-4,
                "mode ({p},{q}): predicted {predicted:.3} Hz, measured {measured:.3} Hz"
            );
        }
    }

    #[test]
    fn a_listening_point_past_the_model_is_refused() {
        let model = string(3, 1e-3, 0.01, 100.0, 0.0);
        let bad = vec![Listen {
            signal: Signal::LinkForce { link: 9, axis: 0 },
            gain: 1.0,
        }];
        let e = AudioWorld::new(model, 44100.0, Integrator::LeapFrog, bad).err();
        assert_eq!(e, Some(AudioError::Listen(0)));
    }
}
