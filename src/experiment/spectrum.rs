//! Excitation spectrum (Welch periodogram) and basic statistics of an input sequence.
//!
//! # Spectrum
//!
//! The one-sided power spectral density of samples u_k taken every `ts` s (fs = 1/ts Hz),
//! estimated by Welch's method: the signal is cut into segments of L samples (L a power of
//! two) overlapping by half; each segment has its own mean removed (so the operating level
//! does not swamp the DC bin), is multiplied by a Hann window w, and transformed with a radix-2
//! FFT, X_j = Σ_k w_k·u_k·e^{−2πi jk/L}. The segment's PSD is
//!
//! P_j = c_j·|X_j|² / (fs·Σ_k w_k²),  c_j = 1 at j = 0 and j = L/2, else 2,
//!
//! at f_j = j·fs/L Hz, j = 0 … L/2 (up to Nyquist, fs/2), in input units² per Hz; the estimate
//! averages the segments. Parseval: Σ_j P_j·fs/L ≈ the variance of u. The dB values are
//! 10·log10(P_j), floored at −300 dB (exact spectral nulls of a binary sequence).
//!
//! A random binary sequence with hold T_h has PSD ∝ sinc²(π f T_h): a main lobe down to its
//! first null at 1/T_h (10 Hz for the thesis hold of 0.1 s), −3 dB near 0.44/T_h.
//!
//! # Statistics
//!
//! [`InputStats`] of a sequence: mean, standard deviation (population, 1/N), the fraction of
//! samples above the midpoint of its range ("at the high level" for a binary sequence), the
//! number of level switches (u_k ≠ u_{k−1}), and the longest run of equal samples.

use thiserror::Error;

use super::prbs::{DesignError, PrbsDesign};

/// Errors of spectrum estimation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SpectrumError {
    /// Too few samples for a spectrum.
    #[error("a spectrum needs at least 4 samples, found {0}")]
    TooShort(usize),
    /// The sample time is not positive and finite.
    #[error("sample time ts = {0} s must be a positive number")]
    BadSampleTime(f64),
    /// A sample is NaN or infinite.
    #[error("sample {0} is not a finite number")]
    NotFinite(usize),
    /// The requested segment length is not a power of two ≥ 4.
    #[error("segment length {0} must be a power of two of at least 4")]
    BadSegment(usize),
    /// The design itself is invalid.
    #[error(transparent)]
    Design(#[from] DesignError),
}

/// A one-sided power spectral density estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Frequencies in Hz, 0 to Nyquist (1/(2·ts)) in steps of 1/(L·ts).
    pub freq_hz: Vec<f64>,
    /// PSD in input units² per Hz.
    pub psd: Vec<f64>,
    /// 10·log10 of the PSD, floored at −300 dB.
    pub power_db: Vec<f64>,
    /// Segment length L in samples.
    pub segment_len: usize,
    /// Number of averaged segments.
    pub segments: usize,
}

impl Spectrum {
    /// ∫ PSD df over all bins (≈ the variance of the signal, by Parseval).
    pub fn total_power(&self) -> f64 {
        let df = self.freq_hz.get(1).copied().unwrap_or(0.0);
        self.psd.iter().sum::<f64>() * df
    }

    /// The PSD at the bin nearest to `f_hz`.
    pub fn psd_at(&self, f_hz: f64) -> Option<f64> {
        let df = *self.freq_hz.get(1)?;
        let j = (f_hz / df).round();
        (j >= 0.0 && (j as usize) < self.psd.len()).then(|| self.psd[j as usize])
    }
}

/// The default Welch segment: 256 samples (2.56 s, 0.39 Hz resolution at ts = 0.01 s), or the
/// largest power of two that fits a shorter signal.
pub const DEFAULT_SEGMENT: usize = 256;

/// In-place iterative radix-2 FFT (decimation in time), X_j = Σ x_k e^{−2πi jk/L}.
/// `re.len()` must equal `im.len()` and be a power of two.
pub fn fft_in_place(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    debug_assert!(n.is_power_of_two() && im.len() == n);
    if n < 2 {
        return;
    }
    let bits = n.trailing_zeros();
    for i in 0..n {
        let j = i.reverse_bits() >> (usize::BITS - bits);
        if j > i {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let ang = -2.0 * std::f64::consts::PI / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                // Twiddles computed directly (not by recurrence) to keep round-off at 1 ulp.
                let (s, c) = (ang * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let tr = re[b] * c - im[b] * s;
                let ti = re[b] * s + im[b] * c;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len *= 2;
    }
}

/// Welch PSD of `u` sampled every `ts` s with Hann segments of `segment` samples (a power of
/// two ≥ 4; `None` = [`DEFAULT_SEGMENT`], shrunk to fit), 50 % overlap, per-segment mean
/// removed (see the module docs for the scaling).
///
/// ```
/// use softpid::experiment::welch;
/// let ts = 0.01;
/// let u: Vec<f64> = (0..2048).map(|k| (2.0 * std::f64::consts::PI * 5.0 * k as f64 * ts).sin()).collect();
/// let s = welch(&u, ts, None).unwrap();
/// let peak = s.psd.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
/// assert!((s.freq_hz[peak] - 5.0).abs() < 0.4);
/// assert!((s.total_power() - 0.5).abs() < 0.01); // variance of a unit sine
/// ```
pub fn welch(u: &[f64], ts: f64, segment: Option<usize>) -> Result<Spectrum, SpectrumError> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(SpectrumError::BadSampleTime(ts));
    }
    if u.len() < 4 {
        return Err(SpectrumError::TooShort(u.len()));
    }
    if let Some(k) = u.iter().position(|v| !v.is_finite()) {
        return Err(SpectrumError::NotFinite(k));
    }
    let l = match segment {
        Some(l) if l < 4 || !l.is_power_of_two() => return Err(SpectrumError::BadSegment(l)),
        Some(l) => l.min(prev_power_of_two(u.len())),
        None => DEFAULT_SEGMENT.min(prev_power_of_two(u.len())),
    };
    let fs = 1.0 / ts;
    let w: Vec<f64> = (0..l)
        .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / l as f64).cos())
        .collect();
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let half = l / 2;
    let mut psd = vec![0.0; half + 1];
    let mut segments = 0;
    let (mut re, mut im) = (vec![0.0; l], vec![0.0; l]);
    let mut start = 0;
    while start + l <= u.len() {
        let seg = &u[start..start + l];
        let mean = seg.iter().sum::<f64>() / l as f64;
        for k in 0..l {
            re[k] = (seg[k] - mean) * w[k];
            im[k] = 0.0;
        }
        fft_in_place(&mut re, &mut im);
        for (j, p) in psd.iter_mut().enumerate() {
            let c = if j == 0 || j == half { 1.0 } else { 2.0 };
            *p += c * (re[j] * re[j] + im[j] * im[j]) / (fs * w2);
        }
        segments += 1;
        start += l / 2;
    }
    for p in &mut psd {
        *p /= segments as f64;
    }
    let freq_hz = (0..=half).map(|j| j as f64 * fs / l as f64).collect();
    let power_db = psd
        .iter()
        .map(|&p| if p > 1e-30 { 10.0 * p.log10() } else { -300.0 })
        .collect();
    Ok(Spectrum {
        freq_hz,
        psd,
        power_db,
        segment_len: l,
        segments,
    })
}

fn prev_power_of_two(n: usize) -> usize {
    if n == 0 {
        0
    } else {
        1 << (usize::BITS - 1 - n.leading_zeros())
    }
}

/// Basic statistics of an input sequence (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct InputStats {
    /// Number of samples.
    pub samples: usize,
    /// Mean (input units).
    pub mean: f64,
    /// Population standard deviation (input units).
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Fraction of samples above the midpoint (min + max)/2, in [0, 1].
    pub high_fraction: f64,
    /// Number of k with u_k ≠ u_{k−1}.
    pub switches: usize,
    /// Longest run of equal consecutive samples, in samples.
    pub longest_run: usize,
    /// Longest run in s (`longest_run · ts`).
    pub longest_run_s: f64,
}

/// Statistics of `u` sampled every `ts` s; `None` for an empty sequence.
///
/// ```
/// use softpid::experiment::input_stats;
/// let s = input_stats(&[25.0, 25.0, 30.0, 30.0, 30.0, 25.0], 0.1).unwrap();
/// assert_eq!((s.switches, s.longest_run), (2, 3));
/// assert!((s.high_fraction - 0.5).abs() < 1e-15 && (s.mean - 27.5).abs() < 1e-12);
/// ```
pub fn input_stats(u: &[f64], ts: f64) -> Option<InputStats> {
    let n = u.len();
    if n == 0 {
        return None;
    }
    let mean = u.iter().sum::<f64>() / n as f64;
    let var = u.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    let min = u.iter().copied().fold(f64::INFINITY, f64::min);
    let max = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mid = 0.5 * (min + max);
    let high = u.iter().filter(|&&v| v > mid).count();
    let (mut switches, mut run, mut longest) = (0, 1, 1);
    for k in 1..n {
        if u[k] == u[k - 1] {
            run += 1;
        } else {
            switches += 1;
            run = 1;
        }
        longest = longest.max(run);
    }
    Some(InputStats {
        samples: n,
        mean,
        std: var.sqrt(),
        min,
        max,
        high_fraction: high as f64 / n as f64,
        switches,
        longest_run: longest,
        longest_run_s: longest as f64 * ts,
    })
}

impl PrbsDesign {
    /// Welch spectrum of the excitation (after the warm-up), default segment.
    pub fn spectrum(&self) -> Result<Spectrum, SpectrumError> {
        welch(&self.excitation()?, self.ts, None)
    }

    /// Statistics of the excitation (after the warm-up).
    pub fn stats(&self) -> Result<InputStats, DesignError> {
        let u = self.excitation()?;
        // validate() guarantees duration ≥ ts, so the excitation is never empty.
        input_stats(&u, self.ts).ok_or(DesignError::NotPositive {
            field: "duration",
            value: self.duration,
        })
    }
}
