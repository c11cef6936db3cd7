//! Graph colouring, in the style of Box2D v3, as the other way to run the links on several
//! threads (issue 10, item 3: "measure both"): the links are coloured so that no two of a colour
//! share a mass; the threads split each colour's links and scatter their forces without
//! owning any mass, and wait at a barrier between colours. The core instead owns ranges of
//! masses and walks the links touching them, one barrier a step ([`crate::core`]).
//!
//! The link force is the naive loop's (`benches/step.rs`, [`crate::naive`]), so that the
//! colouring's own cost — a colour at a time over the masses, a barrier a colour — shows
//! against the naive loop on one thread and its scaling on two. Each mass receives its forces
//! in colour order: the same on any thread count, not the link order of the core's bits.

use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3A;

use crate::{H, K, Net, Stepper, Z};

/// The links of `net` by colour, each colour's in link order: a greedy edge colouring (each
/// link takes the first colour neither end has yet).
fn colours(net: &Net) -> Vec<Vec<u32>> {
    let mut used = vec![0_u64; net.positions.len()];
    let mut colours: Vec<Vec<u32>> = Vec::new();
    for (l, &[a, b]) in net.links.iter().enumerate() {
        let taken = used[a as usize] | used[b as usize];
        let c = (!taken).trailing_zeros() as usize;
        assert!(c < 64, "more than 64 colours");
        used[a as usize] |= 1 << c;
        used[b as usize] |= 1 << c;
        if c == colours.len() {
            colours.push(Vec::new());
        }
        colours[c].push(l as u32);
    }
    colours
}

/// The number of colours the greedy colouring gives `net`.
pub fn colour_count(net: &Net) -> usize {
    colours(net).len()
}

/// A barrier `threads` members spin at (they stay awake between phases, as the core's team).
struct SpinBarrier {
    threads: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
}

impl SpinBarrier {
    fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
        } else {
            while self.generation.load(Ordering::Acquire) == generation {
                std::hint::spin_loop();
            }
        }
    }
}

/// The tables the members share: every write of a phase goes to elements no other member
/// touches in that phase (a colour's links share no mass; the masses are split in ranges).
struct Tables {
    x: *mut Vec3A,
    v: *mut Vec3A,
    f: *mut Vec3A,
}

// SAFETY: the members write disjoint elements between two barriers (see `Tables`).
unsafe impl Sync for Tables {}

impl Tables {
    /// The positions, velocities and forces (a method: a closure then borrows the whole
    /// `Tables`, which is `Sync`, not its pointers).
    fn pointers(&self) -> (*mut Vec3A, *mut Vec3A, *mut Vec3A) {
        (self.x, self.v, self.f)
    }
}

/// The pinned cloth stepped with its links by colour on `threads` threads (the caller and
/// `threads − 1` helpers spawned for each call).
pub fn coloured(net: &'static Net, threads: usize) -> Stepper<'static> {
    let colours = colours(net);
    let mut x: Vec<Vec3A> = net.positions.iter().map(|&p| p.into()).collect();
    let mut v = vec![Vec3A::ZERO; x.len()];
    let mut f = vec![Vec3A::ZERO; x.len()];
    let inv_m: Vec<f32> = net
        .fixed
        .iter()
        .map(|&fx| if fx { 0.0 } else { 1.0 })
        .collect();
    let rest: Vec<f32> = net
        .links
        .iter()
        .map(|&[a, b]| net.positions[a as usize].distance(net.positions[b as usize]))
        .collect();
    let g = Vec3A::new(0.0, -9.81, 0.0);
    Box::new(move |n| {
        let masses = x.len();
        let tables = Tables {
            x: x.as_mut_ptr(),
            v: v.as_mut_ptr(),
            f: f.as_mut_ptr(),
        };
        let barrier = SpinBarrier {
            threads,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
        };
        let share = |len: usize, t: usize| len * t / threads..len * (t + 1) / threads;
        let member = |t: usize| {
            let (x, v, f) = tables.pointers();
            for _ in 0..n {
                // SAFETY (every block below): this member's masses, or its part of a colour,
                // whose links share no mass with the others' parts; a barrier between phases.
                for i in share(masses, t) {
                    unsafe { *f.add(i) = g };
                }
                barrier.wait();
                for colour in &colours {
                    for &l in &colour[share(colour.len(), t)] {
                        let l = l as usize;
                        let [a, b] = net.links[l].map(|e| e as usize);
                        unsafe {
                            let d = *x.add(b) - *x.add(a);
                            let len = d.length();
                            let fl = d * (K * (len - rest[l]) / len) + (*v.add(b) - *v.add(a)) * Z;
                            *f.add(a) += fl;
                            *f.add(b) -= fl;
                        }
                    }
                    barrier.wait();
                }
                for i in share(masses, t) {
                    unsafe {
                        *v.add(i) += *f.add(i) * (H * inv_m[i]);
                        *x.add(i) += *v.add(i) * H;
                    }
                }
                barrier.wait();
            }
        };
        std::thread::scope(|scope| {
            for t in 1..threads {
                let member = &member;
                scope.spawn(move || member(t));
            }
            member(0);
        });
        black_box(&x);
    })
}
