//! Checkpoints of `mass-spring run`: the world's snapshot (`MassSpringSnapshot`) with what the
//! command itself carries — the step, the links broken so far, the starting energy, how many
//! bytes of the CSV belong to the run up to here and their hash — and a fingerprint of the scene
//! file and the arguments that shape the results, so that a checkpoint is never resumed into
//! another run. Written atomically; read back checked whole.
//!
//! Layout: magic `MSCHECKP`, version (u32), the fields below (little-endian), the snapshot's
//! bytes, and an FNV-1a checksum of everything before it.

use std::path::Path;

use bevy_mass_spring_physics::snapshot::{fnv1a, write_atomically};

const MAGIC: &[u8; 8] = b"MSCHECKP";
/// Bumped whenever a field changes.
pub const CHECKPOINT_VERSION: u32 = 1;

/// What `--resume` needs beside the world.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// FNV-1a of the scene file's bytes.
    pub scene_hash: u64,
    /// The arguments that shape the results, as one line (`args_line`).
    pub args: String,
    /// Clock steps run.
    pub step: u64,
    /// Links broken so far.
    pub links_broken: u64,
    /// The energy at step 0.
    pub energy_start: f64,
    /// Bytes of the CSV written up to this step (0 without `--out`).
    pub csv_bytes: u64,
    /// FNV-1a of those bytes.
    pub csv_hash: u64,
    /// The world (`MassSpringSnapshot::to_bytes`).
    pub snapshot: Vec<u8>,
}

/// Reads fields off the checked body, each against its end.
struct Cursor<'a> {
    body: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn bytes(&mut self, n: u64) -> Result<&'a [u8], String> {
        let end = usize::try_from(n)
            .ok()
            .and_then(|n| self.at.checked_add(n))
            .filter(|&end| end <= self.body.len())
            .ok_or("corrupt checkpoint: ends inside a field")?;
        let out = &self.body[self.at..end];
        self.at = end;
        Ok(out)
    }

    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.bytes(8)?.try_into().expect("8 bytes"),
        ))
    }
}

impl Checkpoint {
    /// The checkpoint as bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(self.snapshot.len() + 128);
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        b.extend_from_slice(&self.scene_hash.to_le_bytes());
        b.extend_from_slice(&(self.args.len() as u64).to_le_bytes());
        b.extend_from_slice(self.args.as_bytes());
        for v in [
            self.step,
            self.links_broken,
            self.energy_start.to_bits(),
            self.csv_bytes,
            self.csv_hash,
            self.snapshot.len() as u64,
        ] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&self.snapshot);
        let sum = fnv1a(&b);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    }

    /// Reads a checkpoint, refusing by name a file that is not one, of another version,
    /// truncated or altered.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < MAGIC.len() + 12 || &bytes[..MAGIC.len()] != MAGIC {
            return Err("not a mass-spring checkpoint".into());
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != CHECKPOINT_VERSION {
            return Err(format!(
                "checkpoint format version {version}, this build reads version {CHECKPOINT_VERSION}"
            ));
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if fnv1a(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
            return Err("corrupt checkpoint: checksum mismatch (truncated or altered)".into());
        }
        let mut c = Cursor { body, at: 12 };
        let scene_hash = c.u64()?;
        let args_len = c.u64()?;
        let args = String::from_utf8(c.bytes(args_len)?.to_vec())
            .map_err(|_| "corrupt checkpoint: the arguments are not UTF-8")?;
        let step = c.u64()?;
        let links_broken = c.u64()?;
        let energy_start = f64::from_bits(c.u64()?);
        let csv_bytes = c.u64()?;
        let csv_hash = c.u64()?;
        let snapshot_len = c.u64()?;
        let snapshot = c.bytes(snapshot_len)?.to_vec();
        if c.at != body.len() {
            return Err("corrupt checkpoint: bytes after the world's snapshot".into());
        }
        Ok(Checkpoint {
            scene_hash,
            args,
            step,
            links_broken,
            energy_start,
            csv_bytes,
            csv_hash,
            snapshot,
        })
    }

    /// Writes the checkpoint atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<(), String> {
        write_atomically(path, &self.to_bytes()).map_err(|e| format!("checkpoint {e}"))
    }

    /// Reads the checkpoint at `path`.
    pub fn load(path: &Path) -> Result<Self, String> {
        let bytes = std::fs::read(path)
            .map_err(|e| format!("{}: cannot read the checkpoint: {e}", path.display()))?;
        Self::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_every_damage_refused() {
        let c = Checkpoint {
            scene_hash: 7,
            args: "--steps 100".into(),
            step: 50,
            links_broken: 2,
            energy_start: -1.5,
            csv_bytes: 1234,
            csv_hash: 99,
            snapshot: vec![1, 2, 3, 4, 5],
        };
        let bytes = c.to_bytes();
        assert_eq!(Checkpoint::from_bytes(&bytes).unwrap(), c);
        for cut in 0..bytes.len() {
            assert!(
                Checkpoint::from_bytes(&bytes[..cut]).is_err(),
                "cut at {cut}"
            );
        }
        for at in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[at] ^= 4;
            assert!(Checkpoint::from_bytes(&bad).is_err(), "flip at {at}");
        }
    }
}
