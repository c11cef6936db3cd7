//! Builders: the shapes scenes are made of, expanded into ordinary masses and links with names a
//! file can refer to (`"rope/3"`, `"flag/2_5"`).
//!
//! - `Rope`: `segments + 1` masses on a straight line, spring-dampers between neighbours;
//! - `Cloth`: a grid of `columns × rows` masses, structural, shear and bend links, a pinned edge;
//! - `Lattice`: a 2D or 3D grid linking every pair within `span` cells (miPhysics' topology
//!   creator);
//! - `ParticleBox`: particles with a radius on a grid inside a box (for contacts).

use crate::coords::Coords;
use crate::format::{Builder, LawEntry, LinkEntry, MassEntry, Pin};

impl LawEntry {
    /// The link entry between the masses named `a` and `b`, `length` apart at the start.
    fn link(&self, a: String, b: String, length: f32) -> LinkEntry {
        LinkEntry {
            a,
            b,
            stiffness: self.stiffness,
            damping: self.damping,
            ka: self.ka,
            za: self.za,
            break_distance: self.break_stretch.map(|s| length * (1.0 + s)),
            ..LinkEntry::default()
        }
    }
}

fn distance(a: &Coords, b: &Coords) -> f32 {
    a.0.iter()
        .zip(&b.0)
        .map(|(x, y)| (y - x) * (y - x))
        .sum::<f32>()
        .sqrt()
}

fn lerp(a: &Coords, b: &Coords, t: f32) -> Coords {
    Coords(a.0.iter().zip(&b.0).map(|(x, y)| x + (y - x) * t).collect())
}

fn offset(origin: &Coords, steps: &[(&Coords, f32)]) -> Coords {
    let mut p = origin.0.clone();
    for (step, n) in steps {
        for (x, s) in p.iter_mut().zip(&step.0) {
            *x += s * n;
        }
    }
    Coords(p)
}

fn mass(name: String, position: Coords, fixed: bool, m: Option<f32>) -> MassEntry {
    MassEntry {
        name,
        fixed,
        mass: if fixed { None } else { m },
        position,
        ..MassEntry::default()
    }
}

impl Builder {
    /// How many masses and (at most) links [`Builder::expand`] would produce, without
    /// producing them: a scene can be refused before it fills the memory.
    pub fn size(&self) -> (u64, u64) {
        let u = u64::from;
        match self {
            Builder::Rope { segments, .. } => {
                let n = u((*segments).max(1));
                (n + 1, n)
            }
            Builder::Cloth {
                columns,
                rows,
                shear,
                bend,
                ..
            } => {
                let cells = u(*columns).saturating_mul(u(*rows));
                // Two structural links a mass, two shear, two bend, at most.
                let per = 2 + 2 * u64::from(shear.is_some()) + 2 * u64::from(bend.is_some());
                (cells, cells.saturating_mul(per))
            }
            Builder::Lattice { counts, span, .. } => {
                let dims = counts.len().clamp(1, 3);
                let cells = (0..dims)
                    .map(|d| u(counts.get(d).copied().unwrap_or(1)))
                    .fold(1_u64, u64::saturating_mul);
                // Half the (2 span + 1)^dims − 1 neighbours of each cell.
                let side = u((*span).max(1)).saturating_mul(2).saturating_add(1);
                let hood = (0..dims).fold(1_u64, |n, _| n.saturating_mul(side));
                (cells, cells.saturating_mul(hood / 2))
            }
            Builder::ParticleBox {
                min, max, radius, ..
            } => {
                let step = 2.0 * f64::from(radius.max(1e-6));
                let dims = min.0.len().min(max.0.len());
                let cells = (0..dims)
                    .map(|d| {
                        let n = (f64::from(max.0[d]) - f64::from(min.0[d])) / step;
                        // Saturates at u64::MAX (and NaN to 0), like the expansion's counts.
                        n.floor().max(0.0) as u64
                    })
                    .fold(1_u64, u64::saturating_mul);
                (cells, 0)
            }
        }
    }

    /// The masses and links this shape stands for. Builders never fail: what they produce is
    /// validated with the rest of the file (a wrong vector length is reported on the mass).
    pub fn expand(&self) -> (Vec<MassEntry>, Vec<LinkEntry>) {
        let mut masses: Vec<MassEntry> = Vec::new();
        // Links by end names and law; their lengths are known once every mass is placed.
        let mut pending: Vec<(LawEntry, String, String)> = Vec::new();
        match self {
            Builder::Rope {
                name,
                from,
                to,
                segments,
                mass: m,
                fixed_ends,
                law,
            } => {
                let n = (*segments).max(1);
                for i in 0..=n {
                    let fixed = *fixed_ends && (i == 0 || i == n);
                    masses.push(mass(
                        format!("{name}/{i}"),
                        lerp(from, to, i as f32 / n as f32),
                        fixed,
                        *m,
                    ));
                    if i > 0 {
                        pending.push((*law, format!("{name}/{}", i - 1), format!("{name}/{i}")));
                    }
                }
            }
            Builder::Cloth {
                name,
                origin,
                across,
                down,
                columns,
                rows,
                mass: m,
                radius,
                pin,
                law,
                shear,
                bend,
            } => {
                let id = |i: u32, j: u32| format!("{name}/{i}_{j}");
                for j in 0..*rows {
                    for i in 0..*columns {
                        let fixed = match pin {
                            Pin::None => false,
                            Pin::Top => j == 0,
                            Pin::Left => i == 0,
                            Pin::Corners => j == 0 && (i == 0 || i + 1 == *columns),
                            Pin::Sides => i == 0 || i + 1 == *columns,
                        };
                        let p = offset(origin, &[(across, i as f32), (down, j as f32)]);
                        let mut e = mass(id(i, j), p, fixed, *m);
                        e.radius = *radius;
                        masses.push(e);
                    }
                }
                // Row by row, one kind of link at a time: eight links in a row then join eight
                // consecutive masses to eight consecutive masses, which the solver reads as a
                // run (`mass_spring_core`'s `Model::add_link`).
                let (c, r) = (*columns, *rows);
                let mut kind =
                    |law: &LawEntry, ends: &dyn Fn(u32) -> Option<(u32, u32, u32, u32)>| {
                        for i in 0..c {
                            if let Some((ia, ja, ib, jb)) = ends(i) {
                                pending.push((*law, id(ia, ja), id(ib, jb)));
                            }
                        }
                    };
                for j in 0..r {
                    kind(law, &|i| (i + 1 < c).then_some((i, j, i + 1, j)));
                    kind(law, &|i| (j + 1 < r).then_some((i, j, i, j + 1)));
                    if let Some(s) = shear {
                        let inside = |i: u32| i + 1 < c && j + 1 < r;
                        kind(s, &|i| inside(i).then_some((i, j, i + 1, j + 1)));
                        kind(s, &|i| inside(i).then_some((i + 1, j, i, j + 1)));
                    }
                    if let Some(b) = bend {
                        kind(b, &|i| (i + 2 < c).then_some((i, j, i + 2, j)));
                        kind(b, &|i| (j + 2 < r).then_some((i, j, i, j + 2)));
                    }
                }
            }
            Builder::Lattice {
                name,
                origin,
                counts,
                spacing,
                span,
                mass: m,
                law,
            } => {
                let dims = counts.len().clamp(1, 3);
                let c: [i64; 3] =
                    core::array::from_fn(|d| i64::from(if d < dims { counts[d] } else { 1 }));
                let id = |p: [i64; 3]| {
                    let parts: Vec<String> = p[..dims].iter().map(|v| v.to_string()).collect();
                    format!("{name}/{}", parts.join("_"))
                };
                let cells: Vec<[i64; 3]> = (0..c[2])
                    .flat_map(|k| (0..c[1]).flat_map(move |j| (0..c[0]).map(move |i| [i, j, k])))
                    .collect();
                for p in &cells {
                    let pos = Coords(
                        (0..dims)
                            .map(|d| {
                                origin.0.get(d).copied().unwrap_or(0.0) + p[d] as f32 * spacing
                            })
                            .collect(),
                    );
                    masses.push(mass(id(*p), pos, false, *m));
                }
                // Every pair within `span` cells (Chebyshev), once: q after p in (k, j, i)
                // order. The offsets run in that order too, so q comes in increasing cell order
                // — the links are listed as a pass over every pair would list them, at a cost
                // of (2 span + 1)^dim per cell instead of the number of cells.
                let s = i64::from((*span).max(1));
                let reach = |d: usize| if d < dims { s } else { 0 };
                for p in &cells {
                    for dk in -reach(2)..=reach(2) {
                        for dj in -reach(1)..=reach(1) {
                            for di in -reach(0)..=reach(0) {
                                let q = [p[0] + di, p[1] + dj, p[2] + dk];
                                let inside = (0..3).all(|d| (0..c[d]).contains(&q[d]));
                                if (dk, dj, di) > (0, 0, 0) && inside {
                                    pending.push((*law, id(*p), id(q)));
                                }
                            }
                        }
                    }
                }
            }
            Builder::ParticleBox {
                name,
                min,
                max,
                radius,
                mass: m,
            } => {
                let step = 2.0 * radius.max(1e-6);
                let dims = min.0.len().min(max.0.len());
                let count =
                    |d: usize| (((max.0[d] - min.0[d]) / step).floor() as i64).max(0) as usize;
                let n: Vec<usize> = (0..3)
                    .map(|d| if d < dims { count(d) } else { 1 })
                    .collect();
                let mut k = 0;
                for z in 0..n[2] {
                    for y in 0..n[1] {
                        for x in 0..n[0] {
                            let idx = [x, y, z];
                            let pos = Coords(
                                (0..dims)
                                    .map(|d| min.0[d] + radius + idx[d] as f32 * step)
                                    .collect(),
                            );
                            let mut e = mass(format!("{name}/{k}"), pos, false, *m);
                            e.radius = Some(*radius);
                            masses.push(e);
                            k += 1;
                        }
                    }
                }
            }
        }
        let at: std::collections::HashMap<&str, &Coords> = masses
            .iter()
            .map(|m| (m.name.as_str(), &m.position))
            .collect();
        let links = pending
            .into_iter()
            .map(|(law, a, b)| {
                let length = distance(at[a.as_str()], at[b.as_str()]);
                law.link(a, b, length)
            })
            .collect();
        (masses, links)
    }
}
