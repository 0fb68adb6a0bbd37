//! Vibration analysis (paper §8.1, Figure 7; SPEC §7): amplitude spectrum of the femur
//! acceleration.
//!
//! The integrator's steps are not uniform, so a signal is first resampled on a uniform
//! grid at `rate` Hz by linear interpolation ([`resample_uniform`]); choose the rate at
//! least twice the highest frequency of interest (a signal with steps of at least
//! `integrator.min_step` = 5e-5 s holds no information above 10 kHz). The mean is
//! removed, a window applied, and the one-sided amplitude spectrum computed with an FFT
//! (`rustfft`), normalised so a sinusoid `A·sin(2πft)` shows a peak of height A
//! (the window's coherent gain is divided out). Peak frequencies are refined by
//! parabolic interpolation of the log-amplitude over the three bins around a maximum.

use rustfft::{num_complex::Complex, FftPlanner};

/// Window applied before the FFT.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Window {
    /// No window (rectangular).
    Rectangular,
    /// Hann window: lower leakage, −31 dB side lobes, 1.5-bin main lobe.
    Hann,
}

/// One-sided amplitude spectrum.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Spectrum {
    /// Bin frequencies [Hz], 0 … rate/2.
    pub freq: Vec<f64>,
    /// Amplitude in the signal's unit (peak height of a sinusoid of that amplitude).
    pub amplitude: Vec<f64>,
}

/// Resample samples `(t[i], v[i])` (t increasing, s) at `rate` Hz from `t[0]` to the last
/// time by linear interpolation.
pub fn resample_uniform(t: &[f64], v: &[f64], rate: f64) -> Vec<f64> {
    if t.is_empty() || t.len() != v.len() || rate <= 0.0 {
        return Vec::new();
    }
    let t0 = t[0];
    let n = ((t[t.len() - 1] - t0) * rate).floor() as usize + 1;
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    for k in 0..n {
        let tk = t0 + k as f64 / rate;
        while j + 1 < t.len() - 1 && t[j + 1] < tk {
            j += 1;
        }
        if j + 1 >= t.len() {
            out.push(v[j]);
            continue;
        }
        let (ta, tb) = (t[j], t[j + 1]);
        let a = if tb > ta {
            ((tk - ta) / (tb - ta)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(v[j] + a * (v[j + 1] - v[j]));
    }
    out
}

/// Amplitude spectrum of uniformly sampled `samples` at `rate` Hz.
pub fn spectrum(samples: &[f64], rate: f64, window: Window) -> Spectrum {
    let n = samples.len();
    if n < 2 {
        return Spectrum::default();
    }
    let mean = samples.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n)
        .map(|i| match window {
            Window::Rectangular => 1.0,
            Window::Hann => 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos(),
        })
        .collect();
    let gain: f64 = w.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = samples
        .iter()
        .zip(&w)
        .map(|(x, wi)| Complex::new((x - mean) * wi, 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let half = n / 2 + 1;
    let mut freq = Vec::with_capacity(half);
    let mut amplitude = Vec::with_capacity(half);
    for (k, c) in buf.iter().take(half).enumerate() {
        freq.push(k as f64 * rate / n as f64);
        let scale = if k == 0 || (n % 2 == 0 && k == n / 2) {
            1.0
        } else {
            2.0
        };
        amplitude.push(c.norm() * scale / (n as f64 * gain));
    }
    Spectrum { freq, amplitude }
}

/// The `count` highest local maxima above `min_freq` [Hz], as (frequency [Hz],
/// amplitude), highest first; frequencies refined by parabolic interpolation.
pub fn peaks(s: &Spectrum, count: usize, min_freq: f64) -> Vec<(f64, f64)> {
    let a = &s.amplitude;
    if a.len() < 3 {
        return Vec::new();
    }
    let df = s.freq[1] - s.freq[0];
    let mut found: Vec<(f64, f64)> = (1..a.len() - 1)
        .filter(|&k| s.freq[k] >= min_freq && a[k] > a[k - 1] && a[k] >= a[k + 1] && a[k] > 0.0)
        .map(|k| {
            let (l, c, r) = (
                a[k - 1].max(1e-300).ln(),
                a[k].ln(),
                a[k + 1].max(1e-300).ln(),
            );
            let den = l - 2.0 * c + r;
            let off = if den.abs() > 0.0 {
                (0.5 * (l - r) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            (s.freq[k] + off * df, a[k])
        })
        .collect();
    found.sort_by(|x, y| y.1.total_cmp(&x.1));
    found.truncate(count);
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn fft_of_a_sinusoid_finds_its_frequency_and_amplitude() {
        let rate = 20_000.0;
        let n = 10_000; // 0.5 s, 2 Hz bins
                        // on a bin: amplitude exact with the rectangular window
        let x: Vec<f64> = (0..n)
            .map(|i| 3.0 * (2.0 * PI * 1234.0 * i as f64 / rate).sin() + 0.7)
            .collect();
        let s = spectrum(&x, rate, Window::Rectangular);
        let p = peaks(&s, 1, 10.0)[0];
        assert!((p.0 - 1234.0).abs() < 1e-3, "{p:?}");
        assert!((p.1 - 3.0).abs() < 1e-9, "{p:?}");
        // off a bin with Hann: frequency within a tenth of a bin, amplitude within 16 %
        let f = 4567.3;
        let x: Vec<f64> = (0..n)
            .map(|i| 0.25 * (2.0 * PI * f * i as f64 / rate + 0.3).sin())
            .collect();
        let s = spectrum(&x, rate, Window::Hann);
        let p = peaks(&s, 1, 10.0)[0];
        assert!((p.0 - f).abs() < 0.2, "{p:?}");
        assert!((p.1 / 0.25 - 1.0).abs() < 0.16, "{p:?}");
    }

    #[test]
    fn two_tones_are_both_found_in_order_of_amplitude() {
        let rate = 50_000.0;
        let n = 25_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                0.5 * (2.0 * PI * 12_000.0 * t).sin() + 2.0 * (2.0 * PI * 900.0 * t).sin()
            })
            .collect();
        let p = peaks(&spectrum(&x, rate, Window::Hann), 2, 1.0);
        assert!(
            (p[0].0 - 900.0).abs() < 1.0 && (p[1].0 - 12_000.0).abs() < 1.0,
            "{p:?}"
        );
    }

    #[test]
    fn resampling_reproduces_a_linear_signal() {
        let t = [0.0, 0.1, 0.15, 0.4, 1.0];
        let v: Vec<f64> = t.iter().map(|x| 2.0 * x + 1.0).collect();
        let r = resample_uniform(&t, &v, 10.0);
        assert_eq!(r.len(), 11);
        for (k, y) in r.iter().enumerate() {
            assert!((y - (2.0 * k as f64 / 10.0 + 1.0)).abs() < 1e-12);
        }
    }
}
