//! The same physical scene at another step: what `mass-spring tune` compares. Algorithmic
//! parameters are taken at the rate a scene runs at (`Ka = h² k / m`, `Za = h z / m` with
//! `h = 1 / (sample_rate × substeps)`), so a file that gives `ka` or `za` describes another
//! spring once its rate changes. [`SceneFile::retimed`] rescales them so that `k` and `z` stay
//! what they were; everything given in physical units (and a link's `frequency`, a physical
//! frequency by design, and `damping_ratio`) is left as it is.

use crate::SceneFile;

impl SceneFile {
    /// Steps per simulated second the model runs at: `sample_rate × substeps`.
    pub fn model_rate(&self) -> f64 {
        f64::from(self.sample_rate) * f64::from(self.substeps)
    }

    /// Every algorithmic parameter of the file (`ka`, `za` of links, of builders' laws, of
    /// obstacles), as `(where, name)`, in file order: what a change of rate rescales.
    pub fn algorithmic_parameters(&self) -> Vec<(String, &'static str)> {
        let mut found = Vec::new();
        let mut note = |what: String, ka: Option<f32>, za: Option<f32>| {
            if ka.is_some() {
                found.push((what.clone(), "ka"));
            }
            if za.is_some() {
                found.push((what, "za"));
            }
        };
        for (i, l) in self.links.iter().enumerate() {
            note(format!("link #{i}"), l.ka, l.za);
        }
        for (i, b) in self.builders.iter().enumerate() {
            for (part, law) in builder_laws(b) {
                note(format!("builder #{i} ({part})"), law.ka, law.za);
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            note(format!("obstacle #{i}"), o.ka, o.za);
        }
        found
    }

    /// The file run at `sample_rate` with `substeps` and `integrator`, every `ka` and `za`
    /// rescaled to keep the physical stiffness and damping the file has at its own rate.
    pub fn retimed(&self, sample_rate: f32, substeps: u32, integrator: &str) -> SceneFile {
        let mut out = self.clone();
        out.sample_rate = sample_rate;
        out.substeps = substeps;
        out.integrator = integrator.to_string();
        // h' / h: `Ka ∝ h²`, `Za ∝ h` at fixed k and z.
        let ratio = self.model_rate() / out.model_rate();
        if ratio != 1.0 {
            let ka = |v: &mut Option<f32>| *v = v.map(|ka| retimed_ka(ka, ratio));
            let za = |v: &mut Option<f32>| *v = v.map(|za| retimed_za(za, ratio));
            for l in &mut out.links {
                ka(&mut l.ka);
                za(&mut l.za);
            }
            for b in &mut out.builders {
                for law in builder_laws_mut(b) {
                    ka(&mut law.ka);
                    za(&mut law.za);
                }
            }
            for o in &mut out.obstacles {
                ka(&mut o.ka);
                za(&mut o.za);
            }
        }
        out
    }
}

/// `Ka` at a step `ratio` times the old one, for the same `k`.
pub fn retimed_ka(ka: f32, ratio: f64) -> f32 {
    (f64::from(ka) * ratio * ratio) as f32
}

/// `Za` at a step `ratio` times the old one, for the same `z`.
pub fn retimed_za(za: f32, ratio: f64) -> f32 {
    (f64::from(za) * ratio) as f32
}

fn builder_laws(b: &crate::Builder) -> Vec<(&'static str, &crate::LawEntry)> {
    use crate::Builder::*;
    match b {
        Rope { law, .. } | Lattice { law, .. } => vec![("law", law)],
        Cloth {
            law, shear, bend, ..
        } => {
            let mut laws = vec![("law", law)];
            laws.extend(shear.as_ref().map(|l| ("shear", l)));
            laws.extend(bend.as_ref().map(|l| ("bend", l)));
            laws
        }
        ParticleBox { .. } => Vec::new(),
    }
}

fn builder_laws_mut(b: &mut crate::Builder) -> Vec<&mut crate::LawEntry> {
    use crate::Builder::*;
    match b {
        Rope { law, .. } | Lattice { law, .. } => vec![law],
        Cloth {
            law, shear, bend, ..
        } => {
            let mut laws = vec![law];
            laws.extend(shear.as_mut());
            laws.extend(bend.as_mut());
            laws
        }
        ParticleBox { .. } => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use crate::{HeadlessScene, parse};

    const ROPE: &str = r#"(
        dimension: 1,
        sample_rate: 1000.0,
        substeps: 2,
        masses: [
            (name: "wall", fixed: true, position: (0.0)),
            (name: "bob", mass: 0.5, position: (1.1)),
        ],
        links: [(a: "wall", b: "bob", ka: 0.004, za: 0.0002, rest_length: 1.0)],
    )"#;

    /// The stiffness and damping the solver compiled for the first link.
    fn compiled(file: &crate::SceneFile) -> (f32, f32) {
        let scene = HeadlessScene::<f32>::new(file, "rope", 1).unwrap();
        let law = scene.solver().model().links.law()[0];
        (law.stiffness(), law.damping())
    }

    #[test]
    fn a_retimed_scene_keeps_its_physical_stiffness_and_damping() {
        let file = parse(ROPE, "rope").unwrap();
        // k = Ka m / h² = 0.004 × 0.5 × 2000² = 8000 N/m; z = Za m / h = 0.2 N·s/m.
        let (k, z) = compiled(&file);
        assert!((k - 8000.0).abs() < 1e-3 * 8000.0, "{k}");
        assert!((z - 0.2).abs() < 1e-3 * 0.2, "{z}");
        for (fe, substeps) in [(250.0, 1), (1000.0, 16), (8000.0, 3)] {
            let other = file.retimed(fe, substeps, "rk4");
            assert_eq!(other.integrator, "rk4");
            let (k2, z2) = compiled(&other);
            assert!(
                (k2 / k - 1.0).abs() < 1e-5,
                "{fe} × {substeps}: k {k2} ≠ {k}"
            );
            assert!(
                (z2 / z - 1.0).abs() < 1e-5,
                "{fe} × {substeps}: z {z2} ≠ {z}"
            );
        }
        assert_eq!(
            file.algorithmic_parameters(),
            vec![("link #0".to_string(), "ka"), ("link #0".to_string(), "za")]
        );
    }
}
