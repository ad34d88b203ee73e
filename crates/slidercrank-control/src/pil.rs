//! The processor-in-the-loop protocol: the messages a host and a target board exchange, one
//! request and one reply per controller sample, and their framing (`docs/pil.md`).
//!
//! A frame is `len: u16 LE | payload: len bytes | crc32(payload): u32 LE` (CRC-32 of
//! [`crate::srwnn::crc32`], the zlib one); the payload's first byte is the message type. All
//! numbers are little-endian, floats as their `f32` bit patterns. This module only encodes and
//! decodes (no I/O, no allocation); the target's UART loop and the host's link use it.
//!
//! ```
//! use slidercrank_control::pil::{decode_frame, encode_frame, Request, MAX_FRAME};
//! let mut buf = [0u8; MAX_FRAME];
//! let n = encode_frame(&Request::Hello { version: 1 }.payload(), &mut buf).unwrap();
//! let payload = decode_frame(&buf[..n]).unwrap();
//! assert_eq!(Request::parse(payload), Some(Request::Hello { version: 1 }));
//! ```

use crate::control::{ControlOutput, Fault};
use crate::reference::ReferenceSample;
use crate::srwnn::crc32;

/// Protocol version, exchanged in the handshake.
pub const VERSION: u16 = 1;
/// Largest payload, bytes.
pub const MAX_PAYLOAD: usize = 64;
/// Largest frame (length, payload, CRC), bytes.
pub const MAX_FRAME: usize = MAX_PAYLOAD + 6;

/// A payload: its bytes and length (fixed capacity, no allocation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Payload {
    /// The bytes (only `len` used).
    pub bytes: [u8; MAX_PAYLOAD],
    /// Bytes used.
    pub len: usize,
}

impl Payload {
    fn new(kind: u8) -> Self {
        let mut p = Payload {
            bytes: [0; MAX_PAYLOAD],
            len: 1,
        };
        p.bytes[0] = kind;
        p
    }

    fn put(&mut self, b: &[u8]) {
        let end = self.len + b.len();
        if let Some(dst) = self.bytes.get_mut(self.len..end) {
            dst.copy_from_slice(b);
            self.len = end;
        }
    }

    fn f32(&mut self, v: f32) {
        self.put(&v.to_bits().to_le_bytes());
    }

    /// The used bytes.
    pub fn as_slice(&self) -> &[u8] {
        self.bytes.get(..self.len).unwrap_or(&[])
    }
}

/// Reads fields from a payload in order; every read is checked.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn new(b: &'a [u8]) -> Self {
        Reader { b, at: 1 }
    }

    fn bytes<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.b.get(self.at..self.at + N)?;
        self.at += N;
        let mut out = [0u8; N];
        out.copy_from_slice(s);
        Some(out)
    }

    fn u8(&mut self) -> Option<u8> {
        Some(self.bytes::<1>()?[0])
    }

    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.bytes()?))
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.bytes()?))
    }

    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.bytes()?))
    }

    fn f32(&mut self) -> Option<f32> {
        Some(f32::from_bits(self.u32()?))
    }

    fn f32s<const N: usize>(&mut self) -> Option<[f32; N]> {
        let mut out = [0.0; N];
        for v in out.iter_mut() {
            *v = self.f32()?;
        }
        Some(out)
    }

    /// The payload was read to its end exactly.
    fn done(&self) -> bool {
        self.at == self.b.len()
    }
}

/// Message types (the payload's first byte).
mod kind {
    pub const HELLO: u8 = 0x01;
    pub const RESET: u8 = 0x02;
    pub const STEP: u8 = 0x03;
    pub const HELLO_REPLY: u8 = 0x81;
    pub const RESET_REPLY: u8 = 0x82;
    pub const STEP_REPLY: u8 = 0x83;
    pub const ERROR: u8 = 0xFF;
}

/// A host-to-target message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// The handshake: the host's protocol version.
    Hello {
        /// [`VERSION`] of the host.
        version: u16,
    },
    /// Restart the controller; the observer starts from `(q0, qd0)` at the next sample.
    Reset {
        /// Initial positions.
        q0: [f32; 4],
        /// Initial velocity estimate.
        qd0: [f32; 4],
    },
    /// One sample: the measured positions, the reference and the sample time.
    Step {
        /// Measured positions `q`.
        q: [f32; 4],
        /// The reference sample (`t, a, da, dda, theta1, omega1, alpha1`).
        reference: [f32; 7],
        /// Sample time, s.
        dt: f32,
    },
}

impl Request {
    /// The message's payload.
    pub fn payload(&self) -> Payload {
        match *self {
            Request::Hello { version } => {
                let mut p = Payload::new(kind::HELLO);
                p.put(&version.to_le_bytes());
                p
            }
            Request::Reset { q0, qd0 } => {
                let mut p = Payload::new(kind::RESET);
                q0.iter().chain(&qd0).for_each(|v| p.f32(*v));
                p
            }
            Request::Step { q, reference, dt } => {
                let mut p = Payload::new(kind::STEP);
                q.iter().chain(&reference).for_each(|v| p.f32(*v));
                p.f32(dt);
                p
            }
        }
    }

    /// Parses a payload; `None` if it is not a well-formed request.
    pub fn parse(b: &[u8]) -> Option<Self> {
        let mut r = Reader::new(b);
        let m = match *b.first()? {
            kind::HELLO => Request::Hello { version: r.u16()? },
            kind::RESET => Request::Reset {
                q0: r.f32s()?,
                qd0: r.f32s()?,
            },
            kind::STEP => Request::Step {
                q: r.f32s()?,
                reference: r.f32s()?,
                dt: r.f32()?,
            },
            _ => return None,
        };
        r.done().then_some(m)
    }
}

/// A target-to-host message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reply {
    /// The handshake's answer: the target's protocol version, the hash of its controller
    /// configuration ([`config_hash`]) and the board's name hash (informative).
    Hello {
        /// [`VERSION`] of the target.
        version: u16,
        /// [`config_hash`] of the configuration the target runs.
        config_hash: u64,
    },
    /// The reset was done (`ok = false`: the initial state was rejected).
    Reset {
        /// Whether the controller accepted the initial state.
        ok: bool,
    },
    /// One sample's output and its cost on the target.
    Step {
        /// `force, u_smc, u_nn, e4, s4, weight_norm`.
        out: [f32; 6],
        /// The force limit clipped the output.
        saturated: bool,
        /// [`fault_code`] of the sample's fault.
        fault: u8,
        /// The step's cost as the target measured it, in its timer's ticks.
        ticks: u32,
    },
    /// The request could not be parsed (bad length, CRC or type).
    Error {
        /// What was wrong: 1 CRC, 2 length, 3 unknown or malformed message.
        code: u8,
    },
}

impl Reply {
    /// The message's payload.
    pub fn payload(&self) -> Payload {
        match *self {
            Reply::Hello {
                version,
                config_hash,
            } => {
                let mut p = Payload::new(kind::HELLO_REPLY);
                p.put(&version.to_le_bytes());
                p.put(&config_hash.to_le_bytes());
                p
            }
            Reply::Reset { ok } => {
                let mut p = Payload::new(kind::RESET_REPLY);
                p.put(&[u8::from(ok)]);
                p
            }
            Reply::Step {
                out,
                saturated,
                fault,
                ticks,
            } => {
                let mut p = Payload::new(kind::STEP_REPLY);
                out.iter().for_each(|v| p.f32(*v));
                p.put(&[u8::from(saturated), fault]);
                p.put(&ticks.to_le_bytes());
                p
            }
            Reply::Error { code } => {
                let mut p = Payload::new(kind::ERROR);
                p.put(&[code]);
                p
            }
        }
    }

    /// Parses a payload; `None` if it is not a well-formed reply.
    pub fn parse(b: &[u8]) -> Option<Self> {
        let mut r = Reader::new(b);
        let m = match *b.first()? {
            kind::HELLO_REPLY => Reply::Hello {
                version: r.u16()?,
                config_hash: r.u64()?,
            },
            kind::RESET_REPLY => Reply::Reset { ok: r.u8()? != 0 },
            kind::STEP_REPLY => Reply::Step {
                out: r.f32s()?,
                saturated: r.u8()? != 0,
                fault: r.u8()?,
                ticks: r.u32()?,
            },
            kind::ERROR => Reply::Error { code: r.u8()? },
            _ => return None,
        };
        r.done().then_some(m)
    }

    /// The step reply of a controller output.
    pub fn step(out: &ControlOutput<f32>, ticks: u32) -> Self {
        Reply::Step {
            out: [
                out.force,
                out.u_smc,
                out.u_nn,
                out.e4,
                out.s4,
                out.weight_norm,
            ],
            saturated: out.saturated,
            fault: fault_code(out.fault),
            ticks,
        }
    }
}

/// The code of a fault, on the wire and in the simulator's record (0 none, 1 non-finite
/// input, 2 non-finite output, 3 measurement rejected by the observer's gates).
pub fn fault_code(f: Fault) -> u8 {
    match f {
        Fault::None => 0,
        Fault::NonFiniteInput => 1,
        Fault::NonFiniteOutput => 2,
        Fault::MeasurementRejected => 3,
    }
}

/// The fault of a wire code (unknown codes read as a non-finite output).
pub fn fault_from_code(c: u8) -> Fault {
    match c {
        0 => Fault::None,
        1 => Fault::NonFiniteInput,
        3 => Fault::MeasurementRejected,
        _ => Fault::NonFiniteOutput,
    }
}

/// The reference sample as the seven floats of [`Request::Step`].
pub fn reference_fields(r: &ReferenceSample<f32>) -> [f32; 7] {
    [r.t, r.a, r.da, r.dda, r.theta1, r.omega1, r.alpha1]
}

/// The reference sample of the seven floats of [`Request::Step`].
pub fn reference_from_fields(v: &[f32; 7]) -> ReferenceSample<f32> {
    ReferenceSample {
        t: v[0],
        a: v[1],
        da: v[2],
        dda: v[3],
        theta1: v[4],
        omega1: v[5],
        alpha1: v[6],
    }
}

/// Why a frame was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// The payload is empty or longer than [`MAX_PAYLOAD`], or the buffer is too short.
    Length,
    /// The CRC does not match the payload.
    Crc,
}

/// Writes the frame of `payload` into `out`; returns the frame's length.
pub fn encode_frame(payload: &Payload, out: &mut [u8]) -> Result<usize, FrameError> {
    let p = payload.as_slice();
    let n = p.len();
    if n == 0 || n > MAX_PAYLOAD {
        return Err(FrameError::Length);
    }
    let total = n + 6;
    let frame = out.get_mut(..total).ok_or(FrameError::Length)?;
    frame[..2].copy_from_slice(&(n as u16).to_le_bytes());
    frame[2..2 + n].copy_from_slice(p);
    frame[2 + n..].copy_from_slice(&crc32(p).to_le_bytes());
    Ok(total)
}

/// The payload of a complete frame (length, payload, CRC), checked.
pub fn decode_frame(frame: &[u8]) -> Result<&[u8], FrameError> {
    let len = frame.get(..2).ok_or(FrameError::Length)?;
    let n = usize::from(u16::from_le_bytes([len[0], len[1]]));
    if n == 0 || n > MAX_PAYLOAD || frame.len() != n + 6 {
        return Err(FrameError::Length);
    }
    let payload = &frame[2..2 + n];
    let crc = &frame[2 + n..];
    if crc32(payload).to_le_bytes() != [crc[0], crc[1], crc[2], crc[3]] {
        return Err(FrameError::Crc);
    }
    Ok(payload)
}

/// FNV-1a (64 bit) of a configuration's `Debug` text: every field, gains, limits, weights
/// (floats as Rust prints them, the shortest text that reads back to the same value, so the
/// same on every platform). Two builds with any setting changed give different hashes.
///
/// ```
/// use slidercrank_control::hybrid::HybridConfig;
/// use slidercrank_control::pil::config_hash;
/// let a = HybridConfig::<f32, 2, 2>::paper();
/// let mut b = a;
/// b.smc.kb += 1.0;
/// assert_ne!(config_hash(&a), config_hash(&b));
/// assert_eq!(config_hash(&a), config_hash(&HybridConfig::<f32, 2, 2>::paper()));
/// ```
pub fn config_hash<C: core::fmt::Debug>(cfg: &C) -> u64 {
    struct Fnv(u64);
    impl core::fmt::Write for Fnv {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            for b in s.bytes() {
                self.0 ^= u64::from(b);
                self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
            }
            Ok(())
        }
    }
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let _ = core::fmt::write(&mut h, format_args!("{cfg:?}"));
    h.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_and_corruption_is_caught() {
        let msgs = [
            Request::Hello { version: VERSION },
            Request::Reset {
                q0: [1.0, -2.0, 0.5, 0.3],
                qd0: [0.0; 4],
            },
            Request::Step {
                q: [0.1, 0.2, -0.3, 0.29],
                reference: [0.0, 0.3, 0.1, -1.0, 0.5, 2.5, 0.0],
                dt: 1e-3,
            },
        ];
        let mut buf = [0u8; MAX_FRAME];
        for m in msgs {
            let n = encode_frame(&m.payload(), &mut buf).unwrap();
            assert_eq!(Request::parse(decode_frame(&buf[..n]).unwrap()), Some(m));
            for i in 0..n {
                let mut bad = buf;
                bad[i] ^= 0x10;
                let got = decode_frame(&bad[..n]).ok().and_then(Request::parse);
                assert!(!matches!(got, Some(p) if p == m), "byte {i} flipped");
            }
            assert_eq!(decode_frame(&buf[..n - 1]), Err(FrameError::Length));
        }
        let r = Reply::Step {
            out: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            saturated: true,
            fault: 2,
            ticks: 175,
        };
        let n = encode_frame(&r.payload(), &mut buf).unwrap();
        assert_eq!(Reply::parse(decode_frame(&buf[..n]).unwrap()), Some(r));
        // A payload with a trailing byte is not a message.
        let mut p = r.payload();
        p.put(&[0]);
        assert_eq!(Reply::parse(p.as_slice()), None);
    }
}
