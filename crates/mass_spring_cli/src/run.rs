//! `mass-spring run`: a scene stepped headless through the plugin, its states written as CSV
//! rows and its summary as JSON — with crash-safe checkpoints (`--checkpoint`,
//! `--checkpoint-every`) and `--resume`, which continues a killed run so that its CSV and
//! summary are those of the run that was never interrupted, and offline rendering of listened
//! masses to a WAV (`--wav`, [`crate::wav`]).

use std::fs::File;
use std::io::{BufWriter, Read as _, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use bevy_mass_spring_physics::snapshot::{FNV_BASIS, fnv1a, fnv1a_extend};
use bevy_mass_spring_physics::{
    LinkBroken, MassSpringSnapshot, PhysicsVector, SimulationDiverged, StabilityWarning,
};
use mass_spring_core::State;
use mass_spring_scene::{HeadlessScene, SceneFile};
use serde_json::json;

use crate::checkpoint::Checkpoint;
use crate::wav::{Listen, WavFormat, Written, write_wav};
use crate::{RunArgs, refused, start};

/// The CSV being written, with its length and running hash (what a checkpoint records).
struct Csv {
    out: BufWriter<File>,
    bytes: u64,
    hash: u64,
}

impl Write for Csv {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.out.write(buf)?;
        self.hash = fnv1a_extend(self.hash, &buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

impl Csv {
    /// A new CSV at `path`, with its header.
    fn create(path: &Path) -> Result<Self, String> {
        let f = File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut csv = Csv {
            out: BufWriter::new(f),
            bytes: 0,
            hash: FNV_BASIS,
        };
        writeln!(csv, "step,time,name,x,y,z,vx,vy,vz").map_err(|e| e.to_string())?;
        Ok(csv)
    }

    /// The CSV of an interrupted run, cut back to the checkpoint's bytes: from `partial` if it
    /// is there, else from the finished `out`. Refused (nothing touched) if neither begins
    /// with the bytes the checkpoint recorded.
    fn resume(out: &Path, partial: &Path, c: &Checkpoint) -> Result<Self, String> {
        let source = [partial, out]
            .into_iter()
            .find(|p| p.exists())
            .ok_or_else(|| {
                format!(
                    "{}: nothing to resume (neither it nor {} exists)",
                    out.display(),
                    partial.display()
                )
            })?;
        let mut prefix = Vec::new();
        File::open(source)
            .and_then(|f| f.take(c.csv_bytes).read_to_end(&mut prefix))
            .map_err(|e| format!("{}: {e}", source.display()))?;
        if (prefix.len() as u64) < c.csv_bytes || fnv1a(&prefix) != c.csv_hash {
            return Err(format!(
                "{}: does not begin with the {} bytes the checkpoint recorded (another run's output?)",
                source.display(),
                c.csv_bytes
            ));
        }
        let f = if source == partial {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(partial)
                .map_err(|e| format!("{}: {e}", partial.display()))?;
            f.set_len(c.csv_bytes)
                .map_err(|e| format!("{}: {e}", partial.display()))?;
            f
        } else {
            let mut f = File::create(partial).map_err(|e| format!("{}: {e}", partial.display()))?;
            f.write_all(&prefix)
                .map_err(|e| format!("{}: {e}", partial.display()))?;
            f
        };
        let mut out = BufWriter::new(f);
        use std::io::Seek as _;
        out.seek(std::io::SeekFrom::End(0))
            .map_err(|e| format!("{}: {e}", partial.display()))?;
        Ok(Csv {
            out,
            bytes: c.csv_bytes,
            hash: c.csv_hash,
        })
    }

    /// Flushed and on disk: a checkpoint may now count these bytes.
    fn sync(&mut self) -> Result<(), String> {
        self.out.flush().map_err(|e| e.to_string())?;
        self.out.get_ref().sync_data().map_err(|e| e.to_string())
    }
}

/// Writes the CSV rows of every mass at clock step `step`.
fn record<V: PhysicsVector>(
    out: &mut impl Write,
    scene: &HeadlessScene<V>,
    step: u64,
) -> std::io::Result<()> {
    let t = step as f64 / f64::from(scene.clock().sample_rate);
    for (s, name) in scene.states().zip(&scene.spawned().names) {
        let Some(s) = s else { continue };
        let (x, v) = (s.position.to_vec3(), s.velocity.to_vec3());
        writeln!(
            out,
            "{step},{t},{name},{},{},{},{},{},{}",
            x.x, x.y, x.z, v.x, v.y, v.z
        )?;
    }
    Ok(())
}

/// The arguments that shape a run's results, as a checkpoint records them (threads do not:
/// every count gives the same bits).
fn args_line(run: &RunArgs, file: &SceneFile, steps: u64) -> String {
    format!(
        "steps {steps}, sample rate {}, integrator {}, substeps {}, record every {}, out {}",
        file.sample_rate,
        file.integrator,
        file.substeps,
        run.record_every,
        run.out
            .as_ref()
            .map_or("none".into(), |p| p.display().to_string())
    )
}

/// The checkpoint to resume from, checked against this scene and these arguments.
fn checked_resume(path: &Path, scene_hash: u64, args: &str) -> Result<Checkpoint, String> {
    let c = Checkpoint::load(path)?;
    if c.scene_hash != scene_hash {
        return Err(format!(
            "{}: the checkpoint was written for another scene (the file's contents differ)",
            path.display()
        ));
    }
    if c.args != args {
        return Err(format!(
            "{}: the checkpoint was written with other arguments ({}; now {args})",
            path.display(),
            c.args
        ));
    }
    Ok(c)
}

/// The partial CSV beside `out`.
pub(crate) fn partial_of(out: &Path) -> PathBuf {
    out.with_extension("csv.partial")
}

pub(crate) fn run_scene<V: PhysicsVector>(
    run: &RunArgs,
    file: &SceneFile,
    name: &str,
    scene_hash: u64,
) -> Result<(), String> {
    let steps = run.steps.unwrap_or_else(|| {
        (run.seconds.unwrap_or(1.0) * f64::from(file.sample_rate)).round() as u64
    });
    let args = args_line(run, file, steps);
    // Everything about a resume is checked before anything is written.
    let resume = match &run.resume {
        Some(path) => Some(checked_resume(path, scene_hash, &args)?),
        None => None,
    };
    let mut scene = start::<V>(file, name, run.threads)?;
    refused(&mut scene, name)?;
    if run.sleep {
        scene
            .world_mut()
            .insert_resource(bevy_mass_spring_physics::SleepSettings::default());
    }
    let (energy_start, mut done, mut broken) = match &resume {
        Some(c) => {
            let path = run.resume.as_deref().expect("resuming").display();
            let snapshot = MassSpringSnapshot::<V>::from_bytes(&c.snapshot)
                .map_err(|e| format!("{path}: {e}"))?;
            if snapshot.steps() != c.step {
                return Err(format!(
                    "{path}: corrupt checkpoint: its world is at step {}, not {}",
                    snapshot.steps(),
                    c.step
                ));
            }
            snapshot
                .restore(scene.world_mut())
                .map_err(|e| format!("{path}: {e}"))?;
            // The restore compiled the tables again: its verdicts were said at the start.
            scene.drain::<StabilityWarning>();
            (c.energy_start, c.step, c.links_broken)
        }
        None => (scene.energy(), 0, 0),
    };
    let mut csv = match (&run.out, &resume) {
        (None, _) => None,
        (Some(out), None) => Some(Csv::create(&partial_of(out))?),
        (Some(out), Some(c)) => Some(Csv::resume(out, &partial_of(out), c)?),
    };
    if resume.is_none()
        && let Some(w) = csv.as_mut()
    {
        record(w, &scene, 0).map_err(|e| e.to_string())?;
    }
    let mut ears = match &run.wav {
        Some(_) => Some(Ears::new(&run.listen, &scene, name)?),
        None => None,
    };
    let every = run.checkpoint.as_ref().map(|_| {
        run.checkpoint_every
            .unwrap_or(file.sample_rate.round().max(1.0) as u64)
    });
    let bar = indicatif::ProgressBar::new(steps);
    bar.set_position(done);
    let mut divergence = None;
    let mut stepping = 0.0_f64;
    while done < steps && divergence.is_none() {
        // Runs end where a row or a checkpoint is due (multiples of the step count from 0, so
        // a resumed run cuts its runs where the uninterrupted one did), or every 1024 steps
        // for the progress bar.
        let to_next = |k: u64| k - done % k;
        let mut n = to_next(1024).min(steps - done);
        if csv.is_some() {
            n = n.min(to_next(run.record_every));
        }
        if let Some(k) = every {
            n = n.min(to_next(k));
        }
        if ears.is_some() {
            n = 1; // a sample every clock step
        }
        let t = Instant::now();
        let ran = scene.run(n as u32);
        stepping += t.elapsed().as_secs_f64();
        done += ran;
        broken += scene.drain::<LinkBroken>().len() as u64;
        divergence = scene.drain::<SimulationDiverged>().into_iter().next();
        if divergence.is_some() {
            break;
        }
        if let Some(ears) = ears.as_mut() {
            ears.hear(&scene);
        }
        if let Some(w) = csv.as_mut()
            && done % run.record_every == 0
        {
            record(w, &scene, done).map_err(|e| e.to_string())?;
        }
        if let (Some(path), Some(k)) = (&run.checkpoint, every)
            && done % k == 0
        {
            let (csv_bytes, csv_hash) = match csv.as_mut() {
                Some(w) => {
                    w.sync()?;
                    (w.bytes, w.hash)
                }
                None => (0, FNV_BASIS),
            };
            let snapshot =
                MassSpringSnapshot::<V>::capture(scene.world_mut()).map_err(|e| e.to_string())?;
            Checkpoint {
                scene_hash,
                args: args.clone(),
                step: done,
                links_broken: broken,
                energy_start,
                csv_bytes,
                csv_hash,
                snapshot: snapshot.to_bytes(),
            }
            .save(path)?;
        }
        bar.set_position(done);
    }
    bar.finish_and_clear();
    if let (Some(mut w), Some(out)) = (csv, &run.out) {
        w.flush().map_err(|e| e.to_string())?;
        drop(w);
        std::fs::rename(partial_of(out), out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    let heard = match (ears, &run.wav) {
        (Some(ears), Some(path)) => Some(ears.write(path, &scene, run)?),
        _ => None,
    };
    if run.summary {
        let finite = |e: f64| if e.is_finite() { json!(e) } else { json!(null) };
        let factor = |f: Option<f32>| f.map_or(json!(null), |x| json!(x));
        let model = scene.solver().model();
        let summary = json!({
            "steps": done,
            "masses": model.masses.len(),
            "links": model.links.len(),
            "step_seconds": stepping,
            "links_broken": broken,
            "diverged": divergence.is_some(),
            "divergence": divergence.map(|d| json!({
                "step": d.step,
                "cause": d.cause.name(),
                "growth": d.growth.name(),
                "fix": {
                    "stiffness": factor(d.fix.stiffness),
                    "damping": factor(d.fix.damping),
                    "sample_rate": factor(d.fix.sample_rate),
                },
            })),
            "energy_start": finite(energy_start),
            "energy_end": finite(scene.energy()),
        });
        let mut summary = summary;
        if let Some((samples, w)) = heard {
            summary["wav"] = json!({ "samples": samples, "gain": w.gain, "clipped": w.clipped });
        }
        println!("{summary}");
    }
    Ok(())
}

/// The listened masses of a `--wav` run and the samples heard so far.
struct Ears {
    /// Mass index in file order, axis, velocity, and where it started.
    points: Vec<(usize, Listen, f32)>,
    samples: Vec<f32>,
}

impl Ears {
    /// Resolves every `--listen` against the scene: an unknown mass or an axis beyond the
    /// scene's dimension is an error naming it.
    fn new<V: PhysicsVector>(
        specs: &[String],
        scene: &HeadlessScene<V>,
        name: &str,
    ) -> Result<Ears, String> {
        let rate = scene.clock().sample_rate;
        if mass_spring_core::wav::whole_hertz(rate).is_none() {
            return Err(format!(
                "--wav: the sample rate {rate} Hz is not a whole number of Hz (use --sample-rate)"
            ));
        }
        let starts: Vec<Option<State<V>>> = scene.states().collect();
        let mut points = Vec::new();
        for spec in specs {
            let listen = Listen::parse(spec)?;
            let Some(i) = scene.spawned().names.iter().position(|n| *n == listen.mass) else {
                return Err(format!(
                    "--listen {spec}: {name} has no mass named \"{}\"",
                    listen.mass
                ));
            };
            if listen.axis >= V::DIM {
                return Err(format!(
                    "--listen {spec}: {name} is {}D (axes {})",
                    V::DIM,
                    ["x", "x, y", "x, y, z"][V::DIM - 1]
                ));
            }
            let Some(start) = starts[i] else {
                return Err(format!(
                    "--listen {spec}: mass \"{}\" is left out of the simulation",
                    listen.mass
                ));
            };
            let x0 = start.position.to_vec3()[listen.axis];
            points.push((i, listen, x0));
        }
        Ok(Ears {
            points,
            samples: Vec::new(),
        })
    }

    /// One sample: the sum of the listened displacements or velocities now.
    fn hear<V: PhysicsVector>(&mut self, scene: &HeadlessScene<V>) {
        // Only the listened masses are read: this runs every step.
        let (solver, masses) = (scene.solver(), &scene.spawned().masses);
        let sample = self
            .points
            .iter()
            .map(|(i, l, x0)| match solver.state(masses[*i]) {
                Some(s) if l.velocity => s.velocity.to_vec3()[l.axis],
                Some(s) => s.position.to_vec3()[l.axis] - x0,
                None => 0.0,
            })
            .sum::<f32>();
        // A diverged world never reaches the file as noise: non-finite samples are silence.
        self.samples
            .push(if sample.is_finite() { sample } else { 0.0 });
    }

    /// Writes the WAV; warns on stderr of every clipped sample. Returns the sample count.
    fn write<V: PhysicsVector>(
        self,
        path: &Path,
        scene: &HeadlessScene<V>,
        run: &RunArgs,
    ) -> Result<(usize, Written), String> {
        let format = WavFormat {
            float: run.wav_float,
            gain: run.wav_gain,
        };
        let rate = scene.clock().sample_rate as u32;
        let written = write_wav(path, rate, &self.samples, format)?;
        if written.clipped > 0 {
            eprintln!(
                "mass-spring: warning: {} of {} samples beyond full scale at gain {} ({})",
                written.clipped,
                self.samples.len(),
                written.gain,
                if run.wav_float {
                    "kept out of range"
                } else {
                    "clipped"
                }
            );
        }
        Ok((self.samples.len(), written))
    }
}
