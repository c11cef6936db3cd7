//! Offline rendering: `--wav OUT.wav --listen NAME[:x|y|z][:velocity]` samples, at every clock
//! step, a mass's displacement from where it started (or its velocity) along one axis, sums the
//! listened masses and writes the sound at the world's own sample rate — the string of masses
//! as a physical-model synthesiser (`theory.md` §10).
//!
//! The WAV is 16-bit PCM, or 32-bit float with `--wav-float`; normalised to a peak of 1 unless
//! `--wav-gain G` fixes the gain, in which case every clipped sample is counted and warned of.

use std::io::Write;
use std::path::Path;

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

/// How the samples become a file.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WavFormat {
    /// 32-bit float instead of 16-bit PCM.
    pub(crate) float: bool,
    /// A fixed gain instead of normalising to a peak of 1.
    pub(crate) gain: Option<f32>,
}

/// What writing the file did to the samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Written {
    /// The gain applied.
    pub(crate) gain: f32,
    /// Samples beyond ±1 after the gain (clipped in PCM; kept, but out of range, in float).
    pub(crate) clipped: usize,
}

/// Writes `samples` (one channel at `sample_rate` Hz) to `path` as a WAV file, atomically.
pub(crate) fn write_wav(
    path: &Path,
    sample_rate: u32,
    samples: &[f32],
    format: WavFormat,
) -> Result<Written, String> {
    let peak = samples.iter().fold(0.0_f32, |p, s| p.max(s.abs()));
    let gain = format
        .gain
        .unwrap_or(if peak > 0.0 { 1.0 / peak } else { 1.0 });
    let scaled = samples.iter().map(|s| s * gain);
    let clipped = scaled.clone().filter(|s| s.abs() > 1.0).count();
    let (code, bytes_per_sample) = if format.float { (3_u16, 4_u32) } else { (1, 2) };
    let data_len = samples.len() as u32 * bytes_per_sample;
    let mut out = Vec::with_capacity(44 + data_len as usize);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data_len).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16_u32.to_le_bytes());
    out.extend_from_slice(&code.to_le_bytes());
    out.extend_from_slice(&1_u16.to_le_bytes()); // one channel
    out.extend_from_slice(&sample_rate.to_le_bytes());
    out.extend_from_slice(&(sample_rate * bytes_per_sample).to_le_bytes());
    out.extend_from_slice(&(bytes_per_sample as u16).to_le_bytes());
    out.extend_from_slice(&(8 * bytes_per_sample as u16).to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len.to_le_bytes());
    for s in scaled {
        if format.float {
            out.extend_from_slice(&s.to_le_bytes());
        } else {
            let q = (s.clamp(-1.0, 1.0) * 32767.0).round() as i16;
            out.extend_from_slice(&q.to_le_bytes());
        }
    }
    let name = path.display();
    let partial = path.with_extension("wav.partial");
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&partial)?;
        f.write_all(&out)?;
        f.sync_all()?;
        std::fs::rename(&partial, path)
    };
    write().map_err(|e| format!("{name}: {e}"))?;
    Ok(Written { gain, clipped })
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

    #[test]
    fn normalised_pcm_peaks_at_full_scale_and_a_fixed_gain_counts_clipping() {
        let dir = std::env::temp_dir().join(format!("mass-spring-wav-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.wav");
        let samples = [0.0_f32, 0.25, -0.5, 0.125];
        let normalised = WavFormat {
            float: false,
            gain: None,
        };
        let w = write_wav(&path, 8000, &samples, normalised).unwrap();
        assert_eq!(
            w,
            Written {
                gain: 2.0,
                clipped: 0
            }
        );
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), 44 + 8);
        assert_eq!(&bytes[..4], b"RIFF");
        let pcm: Vec<i16> = bytes[44..]
            .chunks(2)
            .map(|c| i16::from_le_bytes([c[0], c[1]]))
            .collect();
        assert_eq!(pcm, [0, 16384, -32767, 8192]);
        let loud = WavFormat {
            float: true,
            gain: Some(3.0),
        };
        let w = write_wav(&path, 8000, &samples, loud).unwrap();
        assert_eq!(
            w,
            Written {
                gain: 3.0,
                clipped: 1
            }
        );
    }
}
