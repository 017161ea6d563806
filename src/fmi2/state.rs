//! FMU states: in memory and serialized, for any model.
//!
//! A state holds the state machine's mode, the experiment's start and stop time and the
//! communication time ([`StateHeader`]), and the model's own part ([`super::model::Model::State`]:
//! its parameters, inputs and physics). Restoring rebuilds the model's physics from them, so a
//! state may be applied to any instance of the same model.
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
//! | 66     | *n*  | payload: the header, then the model's state, both in `postcard` encoding |

use super::erased::ModelType;
use super::machine::{physics_expected, CallResult, Failure, Mode};
use super::variables::{fnv1a64, GUID_LEN};
use serde::{Deserialize, Serialize};
use std::any::Any;

/// Magic number at the start of a serialized state.
pub const MAGIC: [u8; 8] = *b"VBIFMUS\0";
/// Version of the serialized layout (2: the header before the model's state, for every model;
/// 3: a coupled simulation's state is the train stepper's, vehicle DOFs in one vector).
pub const FORMAT_VERSION: u32 = 4;
/// Header length.
pub const HEADER_LEN: usize = 8 + 4 + GUID_LEN + 8 + 8;
/// Tag of a live [`FmuStateBox`].
const LIVE_TAG: u64 = 0x5642_495f_5354_4154; // "VBI_STAT"

/// The layer's part of an FMU state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateHeader {
    pub mode: Mode,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub time: f64,
}

/// Everything an FMU state holds.
pub struct SavedState {
    pub model_type: &'static ModelType,
    pub header: StateHeader,
    /// The model's `Model::State`.
    pub model: Box<dyn Any + Send>,
}

impl SavedState {
    /// Checks that the header and the model's state fit together.
    pub fn check(&self) -> CallResult {
        let h = &self.header;
        let expected = physics_expected(h.mode)?;
        if !h.time.is_finite() || !h.start_time.is_finite() {
            return Err(Failure::error("the FMU state has a non-finite time"));
        }
        if let Some(stop) = h.stop_time {
            if !(stop.is_finite() && stop >= h.start_time) {
                return Err(Failure::error(format!(
                    "the FMU state is inconsistent: stopTime = {stop}, startTime = {}",
                    h.start_time
                )));
            }
        }
        self.model_type
            .check_state(&*self.model, expected, h.time)
            .map_err(|e| Failure::error(format!("the FMU state is inconsistent: {e}")))
    }

    /// Serializes with header and checksum.
    pub fn serialize(&self) -> CallResult<Vec<u8>> {
        let mut payload = postcard::to_allocvec(&self.header)
            .map_err(|e| Failure::error(format!("cannot serialize the FMU state: {e}")))?;
        payload.extend(
            self.model_type
                .encode_state(&*self.model)
                .map_err(|e| Failure::error(format!("cannot serialize the FMU state: {e}")))?,
        );
        frame(self.model_type.guid().map_err(Failure::error)?, &payload)
    }

    /// Checks and decodes a serialized state of `model_type`.
    pub fn deserialize(model_type: &'static ModelType, bytes: &[u8]) -> CallResult<SavedState> {
        let guid = model_type.guid().map_err(Failure::error)?;
        let payload = unframe(bytes, guid, model_type.identifier)?;
        let (header, rest): (StateHeader, &[u8]) = postcard::take_from_bytes(payload)
            .map_err(|e| invalid(format!("payload cannot be decoded: {e}")))?;
        let (model, used) = model_type
            .decode_state(rest)
            .map_err(|e| invalid(format!("payload cannot be decoded: {e}")))?;
        if used != rest.len() {
            return Err(invalid(format!(
                "{} undecoded bytes after the payload",
                rest.len() - used
            )));
        }
        let saved = SavedState {
            model_type,
            header,
            model,
        };
        saved.check()?;
        Ok(saved)
    }
}

/// What an `fmi2FMUstate` points to.
pub struct FmuStateBox {
    tag: u64,
    pub state: SavedState,
}

impl FmuStateBox {
    pub fn new(state: SavedState) -> FmuStateBox {
        FmuStateBox {
            tag: LIVE_TAG,
            state,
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

/// Puts the header of the model with GUID `guid` in front of `payload` (the layout above).
pub fn frame(guid: &str, payload: &[u8]) -> CallResult<Vec<u8>> {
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
pub fn unframe<'a>(bytes: &'a [u8], guid: &str, model: &str) -> CallResult<&'a [u8]> {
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
            "format version {version}, expected {FORMAT_VERSION} (states saved by another version of this FMU cannot be restored)"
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
