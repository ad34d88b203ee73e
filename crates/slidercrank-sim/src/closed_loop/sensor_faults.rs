//! Sensor faults injected into the measurement the controller sees (never into the plant):
//! encoder glitches, dropped samples, a frozen sensor, a cable that reads zero.
//!
//! A [`SensorFault`] corrupts one channel (the crank angle `theta1`, the slider position `a`,
//! or both) on the samples `t_k` in `[start, start + duration)`, after noise and quantization.
//! `theta2` and `theta3` are computed from the crank encoder in a real machine; they follow
//! `theta1`'s fault.

use super::ClosedLoopError;

/// What a fault does to a measured value `y` while it is active.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// The sample is lost: the last good value is held (a zero-order hold in the driver).
    Dropout,
    /// The sample is lost and reads NaN (a driver that reports no value).
    DropoutNan,
    /// The sensor freezes at the value it read just before the fault.
    Freeze,
    /// A constant offset is added (rad or m).
    Bias(f64),
    /// An offset growing from 0 at `rate` per second is added (rad/s or m/s).
    Drift(f64),
    /// The reading is off by `size` (rad or m) on each sample, alternating in sign (an
    /// encoder glitch).
    Spike(f64),
    /// The reading is 0 (a cable that reads zero).
    Zero,
    /// The reading is stuck at the value given (rad or m).
    Stuck(f64),
}

impl FaultKind {
    /// The name Python uses.
    pub fn name(&self) -> &'static str {
        match self {
            FaultKind::Dropout => "dropout",
            FaultKind::DropoutNan => "dropout_nan",
            FaultKind::Freeze => "freeze",
            FaultKind::Bias(_) => "bias",
            FaultKind::Drift(_) => "drift",
            FaultKind::Spike(_) => "spike",
            FaultKind::Zero => "zero",
            FaultKind::Stuck(_) => "stuck",
        }
    }
}

/// Which measured coordinates a fault corrupts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// The crank encoder: `theta1` (and `theta2`, `theta3`, computed from it).
    Theta1,
    /// The slider position `a`.
    Slider,
    /// Both.
    Both,
}

impl Channel {
    /// Whether coordinate `i` of `q` is on this channel.
    fn covers(self, i: usize) -> bool {
        match self {
            Channel::Theta1 => i < 3,
            Channel::Slider => i == 3,
            Channel::Both => true,
        }
    }
}

/// One sensor fault of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorFault {
    /// What it does.
    pub kind: FaultKind,
    /// Which coordinates.
    pub channel: Channel,
    /// First sample time it affects, s.
    pub start: f64,
    /// How long it lasts, s (a sample `t_k` is affected if `start <= t_k < start + duration`).
    pub duration: f64,
}

impl SensorFault {
    /// Checks the times and the value of the kind.
    pub fn validate(&self) -> Result<(), ClosedLoopError> {
        if !(self.start.is_finite() && self.start >= 0.0) {
            return Err(ClosedLoopError::OutOfRange("sensor_faults.start"));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(ClosedLoopError::OutOfRange("sensor_faults.duration"));
        }
        let v = match self.kind {
            FaultKind::Bias(v)
            | FaultKind::Drift(v)
            | FaultKind::Spike(v)
            | FaultKind::Stuck(v) => v,
            _ => 0.0,
        };
        if !v.is_finite() {
            return Err(ClosedLoopError::NonFinite("sensor_faults.value"));
        }
        Ok(())
    }

    fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }
}

/// The faults of a run as it goes: the values a hold or a freeze keeps (allocated once per
/// run, nothing per sample).
#[derive(Clone, Debug)]
pub(crate) struct Injector<'a> {
    faults: &'a [SensorFault],
    /// The measurement the channels read just before each fault (for `Freeze`).
    frozen: Vec<Option<[f64; 4]>>,
    /// The last value handed on (for `Dropout`; before the first sample: none).
    last: Option<[f64; 4]>,
    /// Samples into each fault (for `Spike`'s sign).
    count: Vec<u64>,
}

impl<'a> Injector<'a> {
    pub(crate) fn new(faults: &'a [SensorFault]) -> Self {
        Injector {
            faults,
            frozen: vec![None; faults.len()],
            last: None,
            count: vec![0; faults.len()],
        }
    }

    /// Corrupts `q` (measured at `t`) in place; returns whether any fault was active.
    pub(crate) fn apply(&mut self, t: f64, q: &mut [f64; 4]) -> bool {
        // Before any sample was handed on, a hold or a freeze can only keep this one.
        let last = self.last.unwrap_or(*q);
        let mut any = false;
        for (j, f) in self.faults.iter().enumerate() {
            if !f.active(t) {
                self.frozen[j] = None;
                self.count[j] = 0;
                continue;
            }
            any = true;
            let frozen = *self.frozen[j].get_or_insert(last);
            let n = self.count[j];
            self.count[j] += 1;
            for (i, y) in q.iter_mut().enumerate() {
                if !f.channel.covers(i) {
                    continue;
                }
                *y = match f.kind {
                    FaultKind::Dropout => last[i],
                    FaultKind::DropoutNan => f64::NAN,
                    FaultKind::Freeze => frozen[i],
                    FaultKind::Bias(b) => *y + b,
                    FaultKind::Drift(rate) => *y + rate * (t - f.start),
                    FaultKind::Spike(s) => *y + if n.is_multiple_of(2) { s } else { -s },
                    FaultKind::Zero => 0.0,
                    FaultKind::Stuck(v) => v,
                };
            }
        }
        self.last = Some(*q);
        any
    }
}
