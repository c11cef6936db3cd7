//! The snapshot's fields in file order (`codec.rs` gives the byte primitives): header, clock,
//! solver settings, masses, links, divergence watch, macro-link resources.

use bevy::prelude::*;
use mass_spring_core::{Integrator, State, Vector};

use super::codec::{MAGIC, Reader, SNAPSHOT_VERSION, Writer};
use super::{LinkRecord, MacroLinks, MassRecord, MassSpringSnapshot, SnapshotError, WindRecord};
use crate::clock::{MassSpringClock, StepMode};
use crate::dimension::PhysicsVector;
use crate::divergence::DivergencePolicy;
use crate::gravity::Gravity;
use crate::link::{Condition, Link, OnBreak, Param, Response, Rupture};
use crate::macro_links::{Contacts, Drag, Ground, Gust, Plane};
use crate::pmat::PMat;

type Result<T> = core::result::Result<T, SnapshotError>;

fn corrupt(what: &str, tag: u8) -> SnapshotError {
    SnapshotError::Corrupt(format!("{what}: unknown tag {tag}"))
}

impl Writer {
    fn dense<D: Vector>(&mut self, v: D) {
        for i in 0..D::DIM {
            self.f32(v.coord(i));
        }
    }
    fn vector<V: PhysicsVector>(&mut self, v: V) {
        self.dense(v.to_dense());
    }
    fn param(&mut self, p: Option<Param>) {
        self.option(p, |w, p| {
            let (tag, v) = match p {
                Param::Physical(v) => (0, v),
                Param::Algorithmic(v) => (1, v),
                Param::Frequency(v) => (2, v),
                Param::DampingRatio(v) => (3, v),
            };
            w.u8(tag);
            w.f32(v);
        });
    }
    fn link(&mut self, link: &Link) {
        self.param(link.stiffness);
        self.param(link.damping);
        self.opt_f32(link.rest_length);
        match link.response {
            Response::Linear => self.u8(0),
            Response::Power { exponent } => {
                self.u8(1);
                self.f32(exponent);
            }
            Response::Piecewise {
                knee,
                stiffness_beyond,
            } => {
                self.u8(2);
                self.f32(knee);
                self.f32(stiffness_beyond);
            }
            Response::Attractor {
                strength,
                limit_distance,
            } => {
                self.u8(3);
                self.f32(strength);
                self.f32(limit_distance);
            }
        }
        match link.condition {
            Condition::Always => self.u8(0),
            Condition::Below(d) => {
                self.u8(1);
                self.f32(d);
            }
            Condition::Above(d) => {
                self.u8(2);
                self.f32(d);
            }
            Condition::TensionOnly => self.u8(3),
        }
        self.option(link.rupture, |w, r| {
            w.opt_f32(r.break_distance);
            w.opt_f32(r.break_force);
            w.u8(match r.on_break {
                OnBreak::Deactivate => 0,
                OnBreak::Despawn => 1,
            });
        });
        self.bool(link.broken);
    }
    fn integrator(&mut self, i: Integrator) {
        match i {
            Integrator::LeapFrog => self.u8(0),
            Integrator::SymplecticEuler => self.u8(1),
            Integrator::ExplicitEuler => self.u8(2),
            Integrator::VelocityVerlet => self.u8(3),
            Integrator::Rk4 => self.u8(4),
            Integrator::ImplicitEuler {
                max_iterations,
                tolerance,
            } => {
                self.u8(5);
                self.u32(max_iterations);
                self.f32(tolerance);
            }
        }
    }
    fn clock(&mut self, c: &MassSpringClock) {
        self.f32(c.sample_rate);
        match c.mode {
            StepMode::RealTime => self.u8(0),
            StepMode::Headless { steps_per_run } => {
                self.u8(1);
                self.u32(steps_per_run);
            }
        }
        self.u32(c.max_steps_per_frame);
        self.bool(c.paused);
        self.bool(c.per_step_components);
        let p = c.phase();
        self.u32(p.pending_single_steps);
        self.f64(p.owed_steps);
        self.u64(p.steps);
        self.u64(p.dropped_steps);
        self.bool(p.behind);
        self.f64(p.step_seconds);
    }
}

impl Reader<'_> {
    fn dense<D: Vector>(&mut self, what: &str) -> Result<D> {
        let mut v = Vec3::ZERO;
        for i in 0..D::DIM {
            v[i] = self.f32(what)?;
        }
        Ok(D::from_vec3(v))
    }
    fn vector<V: PhysicsVector>(&mut self, what: &str) -> Result<V> {
        Ok(V::from_dense(self.dense(what)?))
    }
    fn param(&mut self, what: &str) -> Result<Option<Param>> {
        self.option(what, |r| {
            let tag = r.u8(what)?;
            let v = r.f32(what)?;
            Ok(match tag {
                0 => Param::Physical(v),
                1 => Param::Algorithmic(v),
                2 => Param::Frequency(v),
                3 => Param::DampingRatio(v),
                t => return Err(corrupt(what, t)),
            })
        })
    }
    fn link(&mut self) -> Result<Link> {
        let stiffness = self.param("link stiffness")?;
        let damping = self.param("link damping")?;
        let rest_length = self.opt_f32("link rest length")?;
        let response = match self.u8("link response")? {
            0 => Response::Linear,
            1 => Response::Power {
                exponent: self.f32("link response")?,
            },
            2 => Response::Piecewise {
                knee: self.f32("link response")?,
                stiffness_beyond: self.f32("link response")?,
            },
            3 => Response::Attractor {
                strength: self.f32("link response")?,
                limit_distance: self.f32("link response")?,
            },
            t => return Err(corrupt("link response", t)),
        };
        let condition = match self.u8("link condition")? {
            0 => Condition::Always,
            1 => Condition::Below(self.f32("link condition")?),
            2 => Condition::Above(self.f32("link condition")?),
            3 => Condition::TensionOnly,
            t => return Err(corrupt("link condition", t)),
        };
        let rupture = self.option("link rupture", |r| {
            Ok(Rupture {
                break_distance: r.opt_f32("link rupture")?,
                break_force: r.opt_f32("link rupture")?,
                on_break: match r.u8("link rupture")? {
                    0 => OnBreak::Deactivate,
                    1 => OnBreak::Despawn,
                    t => return Err(corrupt("link on_break", t)),
                },
            })
        })?;
        Ok(Link {
            a: Entity::PLACEHOLDER,
            b: Entity::PLACEHOLDER,
            stiffness,
            damping,
            rest_length,
            response,
            condition,
            rupture,
            broken: self.bool("link broken")?,
        })
    }
    fn integrator(&mut self) -> Result<Integrator> {
        Ok(match self.u8("integrator")? {
            0 => Integrator::LeapFrog,
            1 => Integrator::SymplecticEuler,
            2 => Integrator::ExplicitEuler,
            3 => Integrator::VelocityVerlet,
            4 => Integrator::Rk4,
            5 => Integrator::ImplicitEuler {
                max_iterations: self.u32("integrator")?,
                tolerance: self.f32("integrator")?,
            },
            t => return Err(corrupt("integrator", t)),
        })
    }
    fn clock(&mut self) -> Result<MassSpringClock> {
        let mut c = MassSpringClock::new(self.f32("clock sample rate")?);
        c.mode = match self.u8("clock mode")? {
            0 => StepMode::RealTime,
            1 => StepMode::Headless {
                steps_per_run: self.u32("clock mode")?,
            },
            t => return Err(corrupt("clock mode", t)),
        };
        c.max_steps_per_frame = self.u32("clock")?;
        c.paused = self.bool("clock")?;
        c.per_step_components = self.bool("clock")?;
        let phase = crate::clock::ClockPhase {
            pending_single_steps: self.u32("clock")?,
            owed_steps: self.f64("clock")?,
            steps: self.u64("clock")?,
            dropped_steps: self.u64("clock")?,
            behind: self.bool("clock")?,
            step_seconds: self.f64("clock")?,
        };
        c.set_phase(phase);
        Ok(c)
    }
    fn entity(&mut self, what: &str) -> Result<Entity> {
        Entity::try_from_bits(self.u64(what)?)
            .ok_or_else(|| SnapshotError::Corrupt(format!("{what}: not an entity")))
    }
    fn name(&mut self, what: &str) -> Result<Option<String>> {
        self.option(what, |r| r.str(what))
    }
}

/// Bytes a mass record takes at least (for the reader's length checks).
const MIN_RECORD: usize = 8;

impl<V: PhysicsVector> MassSpringSnapshot<V> {
    /// The snapshot as bytes: versioned and checksummed (see [`MassSpringSnapshot::save`]).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.bytes.extend_from_slice(MAGIC);
        w.u32(SNAPSHOT_VERSION);
        w.u32(V::DIM as u32);
        w.clock(&self.clock);
        w.integrator(self.integrator);
        w.u32(self.substeps);
        w.bool(self.frozen);
        w.len(self.masses.len());
        w.len(self.masses_in_tables);
        for m in &self.masses {
            w.option(m.name.as_deref(), |w, n| w.str(n));
            w.u64(m.entity.to_bits());
            w.vector(m.pmat.position);
            w.vector(m.pmat.velocity);
            w.f32(m.pmat.mass);
            w.f32(m.pmat.radius);
            w.option(m.groups, |w, g| w.u32(g));
            w.option(m.external_force, |w, f| w.vector(f));
            w.bool(m.fresh);
        }
        w.len(self.links.len());
        w.len(self.links_in_tables);
        for l in &self.links {
            w.option(l.name.as_deref(), |w, n| w.str(n));
            w.u64(l.entity.to_bits());
            w.u32(l.ends[0]);
            w.u32(l.ends[1]);
            w.link(&l.link);
            w.bool(l.active);
        }
        w.f64(self.watch_kinetic);
        w.u32(self.watch_streak);
        w.f64(self.watch_supplied);
        w.u32(self.watch_since_good);
        w.len(self.watch_good.len());
        for s in &self.watch_good {
            w.dense(s.position);
            w.dense(s.velocity);
        }
        let m = &self.macro_links;
        w.option(m.gravity, |w, g| {
            w.vector(g.acceleration);
            w.u32(g.groups);
        });
        w.option(m.drag, |w, d| {
            w.f32(d.coefficient);
            w.u32(d.groups);
        });
        w.option(m.ground.as_ref(), |w, g| {
            w.len(g.planes.len());
            for p in &g.planes {
                w.vector(p.normal);
                w.f32(p.offset);
            }
            w.f32(g.stiffness);
            w.f32(g.damping);
            w.f32(g.friction);
            w.u32(g.groups);
        });
        w.option(m.wind.as_ref(), |w, wind| {
            w.vector(wind.velocity);
            w.f32(wind.coefficient);
            w.option(wind.gust, |w, g| {
                w.f32(g.amplitude);
                w.f32(g.period);
            });
            w.bool(wind.surfaces);
            w.u32(wind.groups);
        });
        w.option(m.contacts, |w, c| {
            w.f32(c.stiffness);
            w.f32(c.damping);
            w.u32(c.exclude_within_links);
            w.u32(c.groups);
        });
        w.option(m.policy, |w, p| {
            w.u8(match p {
                DivergencePolicy::Pause => 0,
                DivergencePolicy::Reset => 1,
                DivergencePolicy::Continue => 2,
                DivergencePolicy::Freeze => 3,
            })
        });
        w.finish()
    }

    /// Reads the bytes of [`MassSpringSnapshot::to_bytes`]: a wrong magic, version or
    /// dimension, a truncation, a flipped byte or an inconsistent record is refused by name.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let mut r = Reader::new(bytes)?;
        let version = r.u32("version")?;
        if version != SNAPSHOT_VERSION {
            return Err(SnapshotError::Version {
                found: version,
                expected: SNAPSHOT_VERSION,
            });
        }
        let dim = r.u32("dimension")?;
        if dim != V::DIM as u32 {
            return Err(SnapshotError::Dimension {
                found: dim,
                expected: V::DIM as u32,
            });
        }
        let clock = r.clock()?;
        let integrator = r.integrator()?;
        let substeps = r.u32("substeps")?;
        let frozen = r.bool("frozen")?;
        let n = r.len(MIN_RECORD, "masses")?;
        let masses_in_tables = r.len(0, "masses in the tables")?;
        let mut masses = Vec::with_capacity(n);
        for _ in 0..n {
            let name = r.name("mass name")?;
            let entity = r.entity("mass entity")?;
            let pmat = PMat {
                position: r.vector("mass position")?,
                velocity: r.vector("mass velocity")?,
                mass: r.f32("mass")?,
                radius: r.f32("mass radius")?,
            };
            masses.push(MassRecord {
                name,
                entity,
                pmat,
                groups: r.option("mass groups", |r| r.u32("mass groups"))?,
                external_force: r.option("external force", |r| r.vector("external force"))?,
                fresh: r.bool("mass fresh flag")?,
            });
        }
        let n_links = r.len(MIN_RECORD, "links")?;
        let links_in_tables = r.len(0, "links in the tables")?;
        let mut links = Vec::with_capacity(n_links);
        for _ in 0..n_links {
            let name = r.name("link name")?;
            let entity = r.entity("link entity")?;
            let ends = [r.u32("link end")?, r.u32("link end")?];
            if ends.iter().any(|&e| e as usize >= masses.len()) {
                return Err(SnapshotError::Corrupt(format!(
                    "link ends {ends:?} beyond the {} masses",
                    masses.len()
                )));
            }
            let link = r.link()?;
            links.push(LinkRecord {
                name,
                entity,
                ends,
                link,
                active: r.bool("link active")?,
            });
        }
        if masses_in_tables > masses.len() || links_in_tables > links.len() {
            return Err(SnapshotError::Corrupt(
                "table counts beyond the records".into(),
            ));
        }
        let watch_kinetic = r.f64("watch")?;
        let watch_streak = r.u32("watch")?;
        let watch_supplied = r.f64("watch")?;
        let watch_since_good = r.u32("watch")?;
        let good_n = r.len(2 * V::DIM * 4, "watch states")?;
        let mut watch_good = Vec::with_capacity(good_n);
        for _ in 0..good_n {
            watch_good.push(State {
                position: r.dense("watch state")?,
                velocity: r.dense("watch state")?,
            });
        }
        let gravity = r.option("gravity", |r| {
            Ok(Gravity {
                acceleration: r.vector("gravity")?,
                groups: r.u32("gravity")?,
            })
        })?;
        let drag = r.option("drag", |r| {
            Ok(Drag {
                coefficient: r.f32("drag")?,
                groups: r.u32("drag")?,
            })
        })?;
        let ground = r.option("ground", |r| {
            let n = r.len(4 * (V::DIM + 1), "ground planes")?;
            let mut planes = Vec::with_capacity(n);
            for _ in 0..n {
                planes.push(Plane {
                    normal: r.vector("ground plane")?,
                    offset: r.f32("ground plane")?,
                });
            }
            Ok(Ground {
                planes,
                stiffness: r.f32("ground")?,
                damping: r.f32("ground")?,
                friction: r.f32("ground")?,
                groups: r.u32("ground")?,
            })
        })?;
        let wind = r.option("wind", |r| {
            Ok(WindRecord {
                velocity: r.vector("wind")?,
                coefficient: r.f32("wind")?,
                gust: r.option("wind gust", |r| {
                    Ok(Gust {
                        amplitude: r.f32("wind gust")?,
                        period: r.f32("wind gust")?,
                    })
                })?,
                surfaces: r.bool("wind")?,
                groups: r.u32("wind")?,
            })
        })?;
        let contacts = r.option("contacts", |r| {
            Ok(Contacts {
                stiffness: r.f32("contacts")?,
                damping: r.f32("contacts")?,
                exclude_within_links: r.u32("contacts")?,
                groups: r.u32("contacts")?,
            })
        })?;
        let policy = r.option("divergence policy", |r| {
            Ok(match r.u8("divergence policy")? {
                0 => DivergencePolicy::Pause,
                1 => DivergencePolicy::Reset,
                2 => DivergencePolicy::Continue,
                3 => DivergencePolicy::Freeze,
                t => return Err(corrupt("divergence policy", t)),
            })
        })?;
        r.end()?;
        Ok(MassSpringSnapshot {
            clock,
            integrator,
            substeps,
            frozen,
            masses,
            masses_in_tables,
            links,
            links_in_tables,
            watch_kinetic,
            watch_streak,
            watch_supplied,
            watch_since_good,
            watch_good,
            macro_links: MacroLinks {
                gravity,
                drag,
                ground,
                wind,
                contacts,
                policy,
            },
        })
    }
}
