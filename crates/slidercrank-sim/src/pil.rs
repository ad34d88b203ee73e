//! Processor in the loop: a controller that runs on a target board (or the firmware binary
//! under QEMU), seen by the closed-loop runner as a `Controller<f64>`.
//!
//! Every sample, [`TargetController`] rounds the measured positions, the reference and `dt`
//! to `f32`, hands them to its [`Target`] and widens the output back. The target runs the
//! observer and the controller itself (the firmware's `ObservedController`): the velocity the
//! runner passes in the measurement is not used, only the positions, as on a real board.
//! Before the first sample after a reset the target is reset at that sample's positions with
//! a zero velocity estimate.
//!
//! Two targets: [`SerialTarget`] speaks the framed protocol of
//! [`slidercrank_control::pil`] (`docs/pil.md`) over any byte stream (a QEMU socket, a serial
//! port), and [`LocalTarget`] runs the same `f32` controller in this process, which is the
//! host's f32 run that a processor-in-the-loop run must equal bit for bit.
//!
//! [`spawn_qemu`] starts the firmware's `pil` binary under QEMU (the MPS2-AN386 Cortex-M4F
//! board, UART0 on a Unix socket, `-icount shift=0`, so one instruction is one nanosecond of
//! virtual time and a 25 MHz SysTick tick is 40 instructions).

use std::io::{self, Read, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use nalgebra::Vector4;
use slidercrank_control::control::{ControlOutput, Controller, Fault, Measurement};
use slidercrank_control::observed::ObservedController;

use crate::closed_loop::controller::{down_reference, up_output};
use crate::closed_loop::{LoopController, LoopStep};
use slidercrank_control::pil::{
    decode_frame, encode_frame, fault_from_code, reference_fields, Reply, Request, MAX_FRAME,
    MAX_PAYLOAD, VERSION,
};
use slidercrank_control::reference::ReferenceSample;

/// Instructions per SysTick tick of the MPS2 boards under QEMU with `-icount shift=0`
/// (25 MHz clock, one instruction per nanosecond).
pub const QEMU_INSTRUCTIONS_PER_TICK: u32 = 40;

/// What can go wrong with a target.
#[derive(Debug)]
pub enum PilError {
    /// The byte stream failed.
    Io(io::Error),
    /// A frame was malformed or its CRC wrong.
    Frame(&'static str),
    /// The target answered with something else than the request calls for.
    Protocol(&'static str),
    /// The handshake's configuration hash differs from the host's: the firmware runs another
    /// controller configuration.
    ConfigMismatch {
        /// The host's hash.
        host: u64,
        /// The target's hash.
        target: u64,
    },
    /// The protocol versions differ.
    Version {
        /// The target's version.
        target: u16,
    },
    /// The target refused the reset state.
    ResetRefused,
}

impl std::fmt::Display for PilError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PilError::Io(e) => write!(f, "link: {e}"),
            PilError::Frame(w) => write!(f, "bad frame from the target: {w}"),
            PilError::Protocol(w) => write!(f, "protocol error: {w}"),
            PilError::ConfigMismatch { host, target } => write!(
                f,
                "the target runs another controller configuration (hash {target:#018x}, host \
                 {host:#018x}): rebuild the firmware from this configuration"
            ),
            PilError::Version { target } => {
                write!(f, "protocol version {target} on the target, {VERSION} here")
            }
            PilError::ResetRefused => write!(f, "the target refused the initial state"),
        }
    }
}

impl std::error::Error for PilError {}

impl From<io::Error> for PilError {
    fn from(e: io::Error) -> Self {
        PilError::Io(e)
    }
}

/// A controller on a target: reset and one step, in `f32`.
pub trait Target {
    /// Restarts the controller; the observer starts from `(q0, qd0)`.
    fn reset(&mut self, q0: &[f32; 4], qd0: &[f32; 4]) -> Result<(), PilError>;
    /// One sample; returns the output and the step's cost in target ticks (0 if unmeasured).
    fn step(
        &mut self,
        q: &[f32; 4],
        reference: &ReferenceSample<f32>,
        dt: f32,
    ) -> Result<(ControlOutput<f32>, u32), PilError>;
}

/// The firmware's controller run in this process (the host's f32 run).
pub struct LocalTarget<C> {
    /// The observer and controller.
    pub ctrl: ObservedController<f32, C>,
}

impl<C: Controller<f32>> Target for LocalTarget<C> {
    fn reset(&mut self, q0: &[f32; 4], qd0: &[f32; 4]) -> Result<(), PilError> {
        self.ctrl
            .reset(&Vector4::from(*q0), &Vector4::from(*qd0))
            .map_err(|_| PilError::ResetRefused)
    }

    fn step(
        &mut self,
        q: &[f32; 4],
        reference: &ReferenceSample<f32>,
        dt: f32,
    ) -> Result<(ControlOutput<f32>, u32), PilError> {
        Ok((self.ctrl.update(&Vector4::from(*q), reference, dt).1, 0))
    }
}

/// A target at the other end of a byte stream, speaking the framed protocol.
pub struct SerialTarget<S> {
    link: S,
}

impl<S: Read + Write> SerialTarget<S> {
    /// Wraps a connected stream and does the handshake: the target's protocol version must be
    /// [`VERSION`] and its configuration hash must be `config_hash` (see
    /// [`slidercrank_control::pil::config_hash`]).
    pub fn connect(link: S, config_hash: u64) -> Result<Self, PilError> {
        let mut t = SerialTarget { link };
        match t.call(&Request::Hello { version: VERSION })? {
            Reply::Hello {
                version,
                config_hash: h,
            } => {
                if version != VERSION {
                    return Err(PilError::Version { target: version });
                }
                if h != config_hash {
                    return Err(PilError::ConfigMismatch {
                        host: config_hash,
                        target: h,
                    });
                }
                Ok(t)
            }
            _ => Err(PilError::Protocol("expected the handshake's reply")),
        }
    }

    /// Sends a request and reads the reply.
    fn call(&mut self, req: &Request) -> Result<Reply, PilError> {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode_frame(&req.payload(), &mut buf)
            .map_err(|_| PilError::Frame("request too long"))?;
        self.link.write_all(&buf[..n])?;
        self.link.flush()?;
        let mut head = [0u8; 2];
        self.link.read_exact(&mut head)?;
        let len = usize::from(u16::from_le_bytes(head));
        if len == 0 || len > MAX_PAYLOAD {
            return Err(PilError::Frame("length out of range"));
        }
        buf[..2].copy_from_slice(&head);
        self.link.read_exact(&mut buf[2..len + 6])?;
        let payload = decode_frame(&buf[..len + 6]).map_err(|_| PilError::Frame("CRC"))?;
        match Reply::parse(payload) {
            Some(Reply::Error { .. }) => Err(PilError::Protocol("the target refused a frame")),
            Some(r) => Ok(r),
            None => Err(PilError::Frame("unknown reply")),
        }
    }
}

impl<S: Read + Write> Target for SerialTarget<S> {
    fn reset(&mut self, q0: &[f32; 4], qd0: &[f32; 4]) -> Result<(), PilError> {
        match self.call(&Request::Reset { q0: *q0, qd0: *qd0 })? {
            Reply::Reset { ok: true } => Ok(()),
            Reply::Reset { ok: false } => Err(PilError::ResetRefused),
            _ => Err(PilError::Protocol("expected the reset's reply")),
        }
    }

    fn step(
        &mut self,
        q: &[f32; 4],
        reference: &ReferenceSample<f32>,
        dt: f32,
    ) -> Result<(ControlOutput<f32>, u32), PilError> {
        let req = Request::Step {
            q: *q,
            reference: reference_fields(reference),
            dt,
        };
        match self.call(&req)? {
            Reply::Step {
                out,
                saturated,
                fault,
                ticks,
            } => Ok((
                ControlOutput {
                    force: out[0],
                    u_smc: out[1],
                    u_nn: out[2],
                    e4: out[3],
                    s4: out[4],
                    weight_norm: out[5],
                    saturated,
                    fault: fault_from_code(fault),
                },
                ticks,
            )),
            _ => Err(PilError::Protocol("expected a step's reply")),
        }
    }
}

/// A [`Target`] as the closed-loop runner's `Controller<f64>` (see the module docs). Records
/// the cost of every step; the first link error stops the exchange (the later samples hold
/// the last output with [`Fault::NonFiniteOutput`]) and is kept in [`Self::error`].
pub struct TargetController<T> {
    /// The target.
    pub target: T,
    /// The cost of every step since the last reset, target ticks.
    pub ticks: Vec<u32>,
    /// The first error, if any.
    pub error: Option<PilError>,
    primed: bool,
    last: ControlOutput<f64>,
}

impl<T: Target> TargetController<T> {
    /// Wraps a target.
    pub fn new(target: T) -> Self {
        TargetController {
            target,
            ticks: Vec::new(),
            error: None,
            primed: false,
            last: ControlOutput::zero(),
        }
    }

    fn exchange(
        &mut self,
        m: &Measurement<f64>,
        r: &ReferenceSample<f64>,
        dt: f64,
    ) -> Result<ControlOutput<f64>, PilError> {
        let q = [m.q[0] as f32, m.q[1] as f32, m.q[2] as f32, m.q[3] as f32];
        if !self.primed {
            self.target.reset(&q, &[0.0; 4])?;
            self.primed = true;
        }
        let r32 = down_reference::<f32>(r);
        let (o, ticks) = self.target.step(&q, &r32, dt as f32)?;
        self.ticks.push(ticks);
        Ok(up_output(&o))
    }
}

impl<T: Target> Controller<f64> for TargetController<T> {
    fn update(
        &mut self,
        m: &Measurement<f64>,
        r: &ReferenceSample<f64>,
        dt: f64,
    ) -> ControlOutput<f64> {
        if self.error.is_some() {
            return self.last.held(Fault::NonFiniteOutput);
        }
        match self.exchange(m, r, dt) {
            Ok(out) => {
                self.last = out;
                out
            }
            Err(e) => {
                self.error = Some(e);
                self.last.held(Fault::NonFiniteOutput)
            }
        }
    }

    fn reset(&mut self) {
        self.primed = false;
        self.ticks.clear();
        self.last = ControlOutput::zero();
    }
}

/// A [`TargetController`] driven by the runner as an observer + controller composition (the
/// target runs its own observer): [`LoopController::start`] resets the target at the runner's
/// first measurement and velocity estimate (`observer_qd0`), each step sends the measured
/// positions only. The target does not report its estimates, so the record's `q_hat` and
/// `qd_hat` are NaN; the true velocities (`VelocitySource::True`) are not passed on, and the
/// target's network is not read back ([`LoopController::network`] is `None`).
impl<T: Target + Send> LoopController for TargetController<T> {
    fn has_observer(&self) -> bool {
        true
    }

    fn start(&mut self, q0: &Vector4<f64>, qd0: &Vector4<f64>) {
        Controller::reset(self);
        self.error = None;
        let q = [q0[0] as f32, q0[1] as f32, q0[2] as f32, q0[3] as f32];
        let qd = [qd0[0] as f32, qd0[1] as f32, qd0[2] as f32, qd0[3] as f32];
        match self.target.reset(&q, &qd) {
            Ok(()) => self.primed = true,
            Err(e) => self.error = Some(e),
        }
    }

    fn step(
        &mut self,
        q_measured: &Vector4<f64>,
        _qd_true: Option<&Vector4<f64>>,
        reference: &ReferenceSample<f64>,
        dt: f64,
    ) -> LoopStep {
        let m = Measurement {
            q: *q_measured,
            qd: Vector4::zeros(),
        };
        let out = Controller::update(self, &m, reference, dt);
        let nan = Vector4::repeat(f64::NAN);
        LoopStep {
            q_hat: nan,
            qd_hat: nan,
            out,
        }
    }

    fn network(&self) -> Option<crate::closed_loop::network::SrwnnWeights> {
        None
    }
}

/// The firmware's `pil` binary under QEMU, its UART0 on a Unix socket.
pub struct Qemu {
    child: Child,
}

impl Drop for Qemu {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `elf` (the firmware's `pil` binary for `thumbv7em-none-eabihf`) on QEMU's
/// `mps2-an386` board and connects to its UART0 through the Unix socket `socket` (created by
/// QEMU; an old one is removed first). QEMU waits for the connection before it starts the
/// core. The process ends when the returned [`Qemu`] is dropped.
pub fn spawn_qemu(
    elf: &Path,
    socket: &Path,
) -> Result<(Qemu, std::os::unix::net::UnixStream), PilError> {
    let _ = std::fs::remove_file(socket);
    let chardev = format!("socket,id=pil,path={},server=on,wait=on", socket.display());
    let child = Command::new("qemu-system-arm")
        .args(["-machine", "mps2-an386", "-cpu", "cortex-m4"])
        .args(["-display", "none", "-monitor", "none"])
        .args(["-icount", "shift=0"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(["-chardev", &chardev, "-serial", "chardev:pil"])
        .arg("-kernel")
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()?;
    let qemu = Qemu { child };
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        match std::os::unix::net::UnixStream::connect(socket) {
            Ok(s) => return Ok((qemu, s)),
            Err(e) if Instant::now() > deadline => return Err(e.into()),
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}
