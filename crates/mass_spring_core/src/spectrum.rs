//! Spectra of rendered sound: what a string's modes sound like, measured. A Hann-windowed
//! magnitude at any frequency (a DFT at one point), the peak near a frequency found on that
//! continuous spectrum (a scan then a golden-section search: far finer than a bin), and the
//! whole spectrum by FFT for a live picture.

use std::f64::consts::PI;

/// `|Σ w(t) x(t) e^{-i 2π f t / rate}|`, `w` a Hann window over `x`: the windowed spectrum at
/// `f` Hz, at any `f` (not only on bins).
pub fn windowed_magnitude(x: &[f32], rate: f64, f: f64) -> f64 {
    let n = x.len() as f64;
    let w = -2.0 * PI * f / rate;
    let (step_re, step_im) = (w.cos(), w.sin());
    let (mut re, mut im) = (1.0_f64, 0.0_f64);
    let (mut sum_re, mut sum_im) = (0.0, 0.0);
    for (t, &s) in x.iter().enumerate() {
        let hann = 0.5 - 0.5 * (2.0 * PI * t as f64 / n).cos();
        sum_re += hann * f64::from(s) * re;
        sum_im += hann * f64::from(s) * im;
        (re, im) = (re * step_re - im * step_im, re * step_im + im * step_re);
    }
    sum_re.hypot(sum_im)
}

/// The frequency of the windowed spectrum's peak within ±`width` Hz of `guess`: the largest
/// of 25 points, then a golden-section search around it (to ~1e-8 of `width`).
pub fn peak_near(x: &[f32], rate: f64, guess: f64, width: f64) -> f64 {
    let mag = |f| windowed_magnitude(x, rate, f);
    let scan = (-12..=12).map(|k| guess + width * f64::from(k) / 12.0);
    let best = scan
        .max_by(|a, b| mag(*a).total_cmp(&mag(*b)))
        .unwrap_or(guess);
    let (mut lo, mut hi) = (best - width / 12.0, best + width / 12.0);
    let r = (5.0_f64.sqrt() - 1.0) / 2.0;
    for _ in 0..40 {
        let (a, b) = (hi - r * (hi - lo), lo + r * (hi - lo));
        if mag(a) > mag(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    0.5 * (lo + hi)
}

/// A Hann-windowed magnitude spectrum by FFT.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    magnitudes: Vec<f32>,
    bin_hz: f32,
}

impl Spectrum {
    /// The spectrum of `x` (its length rounded down to a power of two; the latest samples
    /// kept) at `rate` Hz: `len/2 + 1` bins `rate/len` apart, magnitudes normalised so that a
    /// sine of amplitude A reads ≈ A at its bin.
    pub fn of(x: &[f32], rate: f32) -> Self {
        let n = if x.is_empty() {
            0
        } else {
            1 << x.len().ilog2()
        };
        let x = &x[x.len() - n..];
        let mut re: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(t, &s)| (0.5 - 0.5 * (2.0 * PI * t as f64 / n as f64).cos()) * f64::from(s))
            .collect();
        let mut im = vec![0.0; n];
        fft(&mut re, &mut im);
        // The Hann window's mean is 1/2: a sine of amplitude A gives A n / 4 at its bin.
        let scale = if n > 0 { 4.0 / n as f64 } else { 0.0 };
        let magnitudes = (0..n / 2 + usize::from(n > 0))
            .map(|k| (re[k].hypot(im[k]) * scale) as f32)
            .collect();
        Spectrum {
            magnitudes,
            bin_hz: if n > 0 { rate / n as f32 } else { 0.0 },
        }
    }

    /// Magnitude per bin, from 0 Hz to `rate / 2`.
    pub fn magnitudes(&self) -> &[f32] {
        &self.magnitudes
    }

    /// Hz between two bins.
    pub fn bin_hz(&self) -> f32 {
        self.bin_hz
    }

    /// The local maxima above `floor` (a magnitude), strongest first, at most `count`, each at
    /// the vertex of the parabola through its bin's log magnitude and its neighbours'.
    pub fn peaks(&self, floor: f32, count: usize) -> Vec<(f32, f32)> {
        let m = &self.magnitudes;
        let mut peaks: Vec<(f32, f32)> = (1..m.len().saturating_sub(1))
            .filter(|&k| m[k] > floor && m[k] > m[k - 1] && m[k] >= m[k + 1])
            .map(|k| {
                let (a, b, c) = (m[k - 1].ln(), m[k].ln(), m[k + 1].ln());
                let denominator = a - 2.0 * b + c;
                let offset = if denominator < 0.0 {
                    (0.5 * (a - c) / denominator).clamp(-0.5, 0.5)
                } else {
                    0.0
                };
                ((k as f32 + offset) * self.bin_hz, m[k])
            })
            .collect();
        peaks.sort_by(|p, q| q.1.total_cmp(&p.1));
        peaks.truncate(count);
        peaks
    }
}

/// In-place iterative radix-2 FFT (`re.len()` a power of two).
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    if n < 2 {
        return;
    }
    let bits = n.ilog2();
    for i in 0..n {
        let j = i.reverse_bits() >> (usize::BITS - bits);
        if j > i {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let angle = -2.0 * PI / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (wr, wi) = ((angle * k as f64).cos(), (angle * k as f64).sin());
                let (a, b) = (start + k, start + k + len / 2);
                let (tr, ti) = (re[b] * wr - im[b] * wi, re[b] * wi + im[b] * wr);
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len *= 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(n: usize, rate: f32, parts: &[(f32, f32)]) -> Vec<f32> {
        (0..n)
            .map(|t| {
                parts
                    .iter()
                    .map(|&(f, a)| a * (2.0 * std::f32::consts::PI * f * t as f32 / rate).sin())
                    .sum()
            })
            .collect()
    }

    #[test]
    fn the_fft_finds_two_tones_at_their_frequencies_and_amplitudes() {
        // 440 Hz at 0.5 and 1234.5 Hz at 0.2, 8192 samples at 44.1 kHz (5.38 Hz bins): the
        // interpolated peaks are within a tenth of a bin, the amplitudes within the Hann
        // window's scalloping loss (15 % at worst, half a bin off).
        let rate = 44_100.0;
        let s = Spectrum::of(&tone(8192, rate, &[(440.0, 0.5), (1234.5, 0.2)]), rate);
        assert_eq!(s.magnitudes().len(), 4097);
        let peaks = s.peaks(0.01, 2);
        assert_eq!(peaks.len(), 2);
        for ((f, a), (ef, ea)) in peaks.into_iter().zip([(440.0, 0.5), (1234.5, 0.2)]) {
            assert!((f - ef).abs() < 0.1 * s.bin_hz(), "{f} Hz against {ef} Hz");
            assert!(a > 0.85 * ea && a < 1.01 * ea, "{a} against {ea}");
        }
    }

    #[test]
    fn the_continuous_peak_is_found_far_finer_than_a_bin() {
        let rate = 44_100.0;
        let x = tone(8192, rate as f32, &[(523.251, 1.0)]);
        let f = peak_near(&x, rate, 520.0, 8.0);
        assert!((f - 523.251).abs() < 1e-3, "{f}");
    }
}
