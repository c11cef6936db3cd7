//! Offline rendering: `--wav OUT.wav --listen NAME[:x|y|z][:velocity]` samples, at every clock
//! step, a mass's displacement from where it started (or its velocity) along one axis, sums the
//! listened masses and writes the sound at the world's own sample rate — the string of masses
//! as a physical-model synthesiser (`theory.md` §10).
//!
//! The WAV is 16-bit PCM, or 32-bit float with `--wav-float`; normalised to a peak of 1 unless
//! `--wav-gain G` fixes the gain, in which case every clipped sample is counted and warned of.

pub(crate) use mass_spring_core::wav::{WavFormat, Written, write_wav};

/// One listened point: a mass, an axis, displacement or velocity.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Listen {
    /// The mass's name in the scene.
    pub(crate) mass: String,
    /// Axis 0, 1, 2 (x, y, z).
    pub(crate) axis: usize,
    /// Velocity instead of displacement.
    pub(crate) velocity: bool,
}

impl Listen {
    /// Parses `NAME[:x|y|z][:velocity]` (axis x by default; a name may itself hold colons, the
    /// suffixes are read from the end).
    pub(crate) fn parse(spec: &str) -> Result<Listen, String> {
        let mut parts: Vec<&str> = spec.split(':').collect();
        let mut listen = Listen {
            mass: String::new(),
            axis: 0,
            velocity: false,
        };
        if parts.last() == Some(&"velocity") {
            listen.velocity = true;
            parts.pop();
        }
        if let Some(axis) = parts
            .last()
            .and_then(|p| ["x", "y", "z"].iter().position(|a| a == p))
            && parts.len() > 1
        {
            listen.axis = axis;
            parts.pop();
        }
        listen.mass = parts.join(":");
        if listen.mass.is_empty() {
            return Err(format!(
                "--listen {spec}: no mass named (NAME[:x|y|z][:velocity])"
            ));
        }
        Ok(listen)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listen_specs_read_from_the_end() {
        let l = |s| Listen::parse(s).unwrap();
        assert_eq!((l("bob").axis, l("bob").velocity), (0, false));
        assert_eq!((l("bob:y").axis, l("bob:y").velocity), (1, false));
        assert_eq!(
            (l("bob:z:velocity").axis, l("bob:z:velocity").velocity),
            (2, true)
        );
        assert_eq!(l("rope/4:velocity").mass, "rope/4");
        assert_eq!(l("a:b:y").mass, "a:b");
        assert!(Listen::parse(":y").is_err());
    }
}
