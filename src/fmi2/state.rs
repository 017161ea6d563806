//! FMU states: in-memory snapshots and their serialized form.
//!
//! A snapshot holds everything needed to continue: the state machine's mode, the parameters,
//! the experiment's start and stop time, the communication time and the physics
//! [`State`]. Restoring rebuilds the simulation from the parameters and restores its state, so
//! a snapshot may be applied to any instance of this FMU.
//!
//! Serialized layout (all integers little-endian):
//!
//! | offset | size | content                                            |
//! |-------:|-----:|----------------------------------------------------|
//! | 0      | 8    | magic `VBIFMUS\0`                                  |
//! | 8      | 4    | format version ([`FORMAT_VERSION`])                |
//! | 12     | 38   | the model's GUID, ASCII                            |
//! | 50     | 8    | payload length *n*                                 |
//! | 58     | 8    | FNV-1a 64 of bytes 0..58 followed by the payload   |
//! | 66     | *n*  | payload: the snapshot in `postcard` encoding       |

use super::instance::{CallResult, Failure, Instance, Mode};
use super::variables::{fnv1a64, guid};
use crate::physics::{Params, Simulation, State};
use serde::{Deserialize, Serialize};

/// Magic number at the start of a serialized state.
pub const MAGIC: [u8; 8] = *b"VBIFMUS\0";
/// Version of the serialized layout.
pub const FORMAT_VERSION: u32 = 1;
/// Length of the GUID field.
pub const GUID_LEN: usize = 38;
/// Header length.
pub const HEADER_LEN: usize = 8 + 4 + GUID_LEN + 8 + 8;
/// Tag of a live [`FmuStateBox`].
const LIVE_TAG: u64 = 0x5642_495f_5354_4154; // "VBI_STAT"

/// Everything an FMU state holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub mode: Mode,
    pub params: Params,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub time: f64,
    pub sim: Option<State>,
    /// `Bridge` and `Vehicle2DOF` only (`None` for `VehicleBridge`, whose serialized form
    /// keeps its layout: the field is not part of it; parts serialize through
    /// [`super::part::serialize_part`]).
    #[serde(skip)]
    pub part: Option<super::part::PartSnapshot>,
}

/// What an `fmi2FMUstate` points to.
pub struct FmuStateBox {
    tag: u64,
    pub snapshot: Snapshot,
}

impl FmuStateBox {
    pub fn new(snapshot: Snapshot) -> FmuStateBox {
        FmuStateBox {
            tag: LIVE_TAG,
            snapshot,
        }
    }
    /// Whether this looks like a live state created by this FMU.
    pub fn is_live(&self) -> bool {
        self.tag == LIVE_TAG
    }
    /// Clears the tag before the box is freed.
    pub fn kill(&mut self) {
        self.tag = 0;
    }
}

impl Snapshot {
    /// Checks that the fields fit together (a simulation state exactly when one is needed).
    pub fn check(&self) -> CallResult {
        if let Some(p) = &self.part {
            return super::part::check_part_snapshot(self, p.kind);
        }
        let needs_sim = match self.mode {
            Mode::Instantiated | Mode::InitializationMode => Some(false),
            Mode::StepComplete | Mode::StepFailed | Mode::Terminated => Some(true),
            Mode::Error => None,
            Mode::StepInProgress | Mode::StepCanceled | Mode::Fatal => {
                return Err(Failure::error(format!(
                    "the FMU state has mode {}, which cannot be restored",
                    self.mode.name()
                )))
            }
        };
        if let Some(n) = needs_sim {
            if n != self.sim.is_some() {
                return Err(Failure::error(format!(
                    "the FMU state is inconsistent: mode {} {} a simulation state",
                    self.mode.name(),
                    if n { "without" } else { "with" }
                )));
            }
        }
        if !self.time.is_finite() || !self.start_time.is_finite() {
            return Err(Failure::error("the FMU state has a non-finite time"));
        }
        if let Some(stop) = self.stop_time {
            if !(stop.is_finite() && stop >= self.start_time) {
                return Err(Failure::error(format!(
                    "the FMU state is inconsistent: stopTime = {stop}, startTime = {}",
                    self.start_time
                )));
            }
        }
        if let Some(sim) = &self.sim {
            // The simulation reports outputs at `sim.time`; the instance's communication time
            // must be the same instant, or GetReal would answer for another time.
            if sim.time != self.time {
                return Err(Failure::error(format!(
                    "the FMU state is inconsistent: communication time {} but simulation time {}",
                    self.time, sim.time
                )));
            }
            let finite = [&sim.prev, &sim.next].iter().all(|g| {
                g.t.is_finite()
                    && g.q
                        .iter()
                        .chain(&g.q_rate)
                        .chain(&g.q_acc)
                        .all(|v| v.is_finite())
                    && g.body
                        .iter()
                        .chain(&g.body_rate)
                        .chain(&g.body_acc)
                        .all(|v| v.is_finite())
            });
            if !finite {
                return Err(Failure::error(
                    "the FMU state holds non-finite simulation values",
                ));
            }
        }
        Ok(())
    }
}

impl Instance {
    /// A snapshot of this instance.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            mode: self.mode,
            params: self.params.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            time: self.time,
            sim: self.sim.as_ref().map(|s| s.state()),
            part: self.part_snapshot(),
        }
    }

    /// Makes `snap` this instance's state; on failure the instance is unchanged.
    pub fn restore(&mut self, snap: &Snapshot) -> CallResult {
        if self.part.is_some() || snap.part.is_some() {
            return self.restore_part(snap);
        }
        snap.check()?;
        // A fresh simulation each time: a failed restore leaves the instance untouched.
        let sim = match &snap.sim {
            None => None,
            Some(state) => {
                let mut sim = Simulation::new(snap.params.clone())
                    .map_err(|e| Failure::error(format!("cannot restore the FMU state: {e}")))?;
                sim.restore(state)
                    .map_err(|e| Failure::error(format!("cannot restore the FMU state: {e}")))?;
                Some(sim)
            }
        };
        self.mode = snap.mode;
        self.params = snap.params.clone();
        self.start_time = snap.start_time;
        self.stop_time = snap.stop_time;
        self.time = snap.time;
        self.sim = sim;
        Ok(())
    }
}

/// Serializes a snapshot with header and checksum.
pub fn serialize(snap: &Snapshot) -> CallResult<Vec<u8>> {
    if let Some(p) = &snap.part {
        return super::part::serialize_part(snap, p);
    }
    frame(guid().map_err(Failure::error)?, &encode(snap)?)
}

/// Checks and decodes a serialized state.
pub fn deserialize(bytes: &[u8]) -> CallResult<Snapshot> {
    let g = guid().map_err(Failure::error)?;
    let snap: Snapshot = decode(unframe(bytes, g, super::variables::MODEL_IDENTIFIER)?)?;
    snap.check()?;
    Ok(snap)
}

/// The `postcard` encoding of a payload.
pub(crate) fn encode<T: Serialize>(value: &T) -> CallResult<Vec<u8>> {
    postcard::to_allocvec(value)
        .map_err(|e| Failure::error(format!("cannot serialize the FMU state: {e}")))
}

/// Decodes a whole payload (no bytes may be left over).
pub(crate) fn decode<T: serde::de::DeserializeOwned>(payload: &[u8]) -> CallResult<T> {
    let (value, rest): (T, &[u8]) = postcard::take_from_bytes(payload)
        .map_err(|e| invalid(format!("payload cannot be decoded: {e}")))?;
    if !rest.is_empty() {
        return Err(invalid(format!(
            "{} undecoded bytes after the payload",
            rest.len()
        )));
    }
    Ok(value)
}

/// Puts the header of the model with GUID `guid` in front of `payload` (the layout above).
pub(crate) fn frame(guid: &str, payload: &[u8]) -> CallResult<Vec<u8>> {
    if guid.len() != GUID_LEN {
        return Err(Failure::error(
            "internal error: GUID has an unexpected length",
        ));
    }
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    let mut hashed = out.clone();
    hashed.extend_from_slice(payload);
    out.extend_from_slice(&fnv1a64(&hashed).to_le_bytes());
    out.extend_from_slice(payload);
    Ok(out)
}

fn invalid(what: String) -> Failure {
    Failure::error(format!("invalid serialized FMU state: {what}"))
}

fn read_u32(b: &[u8], at: usize) -> u32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(a)
}

fn read_u64(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

/// Checks the header of a serialized state of model `model` (GUID `guid`) and returns its
/// payload: magic, version, GUID, length and checksum, each refused with its own reason.
pub(crate) fn unframe<'a>(bytes: &'a [u8], guid: &str, model: &str) -> CallResult<&'a [u8]> {
    if bytes.len() < HEADER_LEN {
        return Err(invalid(format!(
            "{} bytes is shorter than the {HEADER_LEN}-byte header (truncated?)",
            bytes.len()
        )));
    }
    if bytes[0..8] != MAGIC {
        return Err(invalid(
            "wrong magic number (not an FMU state of this library)".into(),
        ));
    }
    let version = read_u32(bytes, 8);
    if version != FORMAT_VERSION {
        return Err(invalid(format!(
            "format version {version}, expected {FORMAT_VERSION}"
        )));
    }
    if &bytes[12..12 + GUID_LEN] != guid.as_bytes() {
        return Err(invalid(format!(
            "made by a different model (GUID {}, expected {guid} of {model})",
            String::from_utf8_lossy(&bytes[12..12 + GUID_LEN])
        )));
    }
    let len = read_u64(bytes, 50);
    let actual = (bytes.len() - HEADER_LEN) as u64;
    if len != actual {
        return Err(invalid(format!(
            "payload length {len} in the header, {actual} bytes present (truncated or padded)"
        )));
    }
    let stored = read_u64(bytes, 58);
    let mut hashed = bytes[0..58].to_vec();
    hashed.extend_from_slice(&bytes[HEADER_LEN..]);
    let computed = fnv1a64(&hashed);
    if stored != computed {
        return Err(invalid(format!(
            "checksum mismatch (stored {stored:016x}, computed {computed:016x}): corrupted"
        )));
    }
    Ok(&bytes[HEADER_LEN..])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Snapshot {
        Snapshot {
            mode: Mode::Instantiated,
            params: Params::preset("train-bridge").unwrap(),
            start_time: 0.0,
            stop_time: Some(2.5),
            time: 0.0,
            sim: None,
            part: None,
        }
    }

    #[test]
    fn round_trip() {
        let s = sample();
        let bytes = serialize(&s).unwrap();
        assert_eq!(deserialize(&bytes).unwrap(), s);
    }

    #[test]
    fn every_single_bit_flip_and_truncation_is_refused() {
        let bytes = serialize(&sample()).unwrap();
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                assert!(deserialize(&b).is_err(), "flip at byte {i} bit {bit}");
            }
            assert!(deserialize(&bytes[..i]).is_err(), "truncated to {i}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(deserialize(&longer).is_err());
    }
}
