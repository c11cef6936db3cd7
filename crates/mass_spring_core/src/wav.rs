//! WAV files of rendered sound: one channel at the world's own rate, 16-bit PCM or 32-bit
//! float, normalised to a peak of 1 or at a fixed gain (every sample past full scale counted),
//! written atomically (a partial file renamed into place).

use std::io::Write;
use std::path::Path;

/// `rate` as a whole number of Hz (≥ 1), what a WAV file and an audio device hold; `None`
/// otherwise.
pub fn whole_hertz(rate: f32) -> Option<u32> {
    (rate.fract() == 0.0 && rate >= 1.0 && rate <= u32::MAX as f32).then_some(rate as u32)
}

/// How the samples become a file.
#[derive(Clone, Copy, Debug)]
pub struct WavFormat {
    /// 32-bit float instead of 16-bit PCM.
    pub float: bool,
    /// A fixed gain instead of normalising to a peak of 1.
    pub gain: Option<f32>,
}

/// What writing the file did to the samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Written {
    /// The gain applied.
    pub gain: f32,
    /// Samples beyond ±1 after the gain (clipped in PCM; kept, but out of range, in float).
    pub clipped: usize,
}

/// Writes `samples` (one channel at `sample_rate` Hz) to `path` as a WAV file, atomically.
pub fn write_wav(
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
