//! Checkpoints: the complete engine state plus the protocol's position, in a small checksummed binary file
//! written atomically at static configurations, so `simulate --resume` continues bit for bit.
//!
//! Layout (little endian): magic `TAPASCK1`, then fields in the order of `encode`, then an FNV-1a 64 checksum
//! of everything before it. f64 values are stored as their bit patterns, so nothing is rounded.

use std::path::Path;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::sim::cell::{Drive, N_WALLS};
use crate::sim::engine::{Kinematics, Loads, Snapshot, WallSlots};
use crate::sim::neighbor::PairSlot;

const MAGIC: &[u8; 8] = b"TAPASCK1";

/// Where the protocol stands: the next tap to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Position {
    /// Taps stored so far, the prepared pack (tap 0) included.
    pub taps_done: u32,
    /// Index in the Γ ramp of the next tap.
    pub gamma_index: u32,
    /// Index within its Γ of the next tap.
    pub tap_in_gamma: u32,
}

/// A checkpoint: protocol position and engine state.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Protocol position.
    pub position: Position,
    /// Engine state.
    pub snapshot: Snapshot,
}

struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn vec3(&mut self, v: &Vector3<f64>) {
        for c in v.iter() {
            self.f64(*c);
        }
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn u64(&mut self) -> std::result::Result<u64, String> {
        let end = self.at + 8;
        let bytes = self
            .buf
            .get(self.at..end)
            .ok_or_else(|| format!("truncated at byte {}", self.at))?;
        self.at = end;
        Ok(u64::from_le_bytes(
            bytes.try_into().map_err(|_| "bad slice".to_string())?,
        ))
    }
    fn f64(&mut self) -> std::result::Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn vec3(&mut self) -> std::result::Result<Vector3<f64>, String> {
        Ok(Vector3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    fn len(&mut self, what: &str, max: u64) -> std::result::Result<usize, String> {
        let n = self.u64()?;
        if n > max {
            return Err(format!("implausible {what} count {n}"));
        }
        Ok(n as usize)
    }
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Serialises a checkpoint.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let mut w = Writer(MAGIC.to_vec());
    let p = c.position;
    w.u64(u64::from(p.taps_done));
    w.u64(u64::from(p.gamma_index));
    w.u64(u64::from(p.tap_in_gamma));
    let s = &c.snapshot;
    w.u64(s.step);
    w.u64(s.builds);
    match s.drive {
        Drive::Rest => w.u64(0),
        Drive::Tap {
            start_step,
            amplitude,
            omega,
            cycle_steps,
        } => {
            w.u64(1);
            w.u64(start_step);
            w.f64(amplitude);
            w.f64(omega);
            w.u64(cycle_steps);
        }
    }
    w.u64(s.kin.len() as u64);
    for ((k, l), (ws, r)) in s.kin.iter().zip(&s.loads).zip(s.walls.iter().zip(&s.reference)) {
        for v in [&k.x, &k.v, &k.omega, &l.force, &l.torque, r] {
            w.vec3(v);
        }
        for i in 0..N_WALLS {
            let c = &ws.wall[i];
            w.vec3(&c.history);
            w.vec3(&c.force);
            w.vec3(&c.tangential);
            w.f64(c.overlap);
        }
    }
    w.u64(s.pairs.len() as u64);
    for p in &s.pairs {
        w.u64(u64::from(p.i) | (u64::from(p.j) << 32));
        for v in [&p.history, &p.force, &p.tangential, &p.torque] {
            w.vec3(v);
        }
        w.f64(p.overlap);
    }
    let sum = fnv1a(&w.0);
    w.u64(sum);
    w.0
}

/// Parses a checkpoint; the error says what is wrong (bad magic, truncation, checksum).
pub fn decode(buf: &[u8]) -> std::result::Result<Checkpoint, String> {
    if buf.len() < 16 || &buf[..8] != MAGIC {
        return Err("not a tapas checkpoint (bad magic)".into());
    }
    let body = &buf[..buf.len() - 8];
    let stored = u64::from_le_bytes(
        buf[buf.len() - 8..]
            .try_into()
            .map_err(|_| "bad length".to_string())?,
    );
    if fnv1a(body) != stored {
        return Err("checksum mismatch (file damaged)".into());
    }
    let mut r = Reader { buf: body, at: 8 };
    let u32_of = |v: u64, what: &str| u32::try_from(v).map_err(|_| format!("{what} {v} out of range"));
    let position = Position {
        taps_done: u32_of(r.u64()?, "taps_done")?,
        gamma_index: u32_of(r.u64()?, "gamma_index")?,
        tap_in_gamma: u32_of(r.u64()?, "tap_in_gamma")?,
    };
    let step = r.u64()?;
    let builds = r.u64()?;
    let drive = match r.u64()? {
        0 => Drive::Rest,
        1 => Drive::Tap {
            start_step: r.u64()?,
            amplitude: r.f64()?,
            omega: r.f64()?,
            cycle_steps: r.u64()?,
        },
        t => return Err(format!("unknown drive tag {t}")),
    };
    let n = r.len("grain", 1 << 28)?;
    let (mut kin, mut loads, mut walls, mut reference) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for _ in 0..n {
        kin.push(Kinematics {
            x: r.vec3()?,
            v: r.vec3()?,
            omega: r.vec3()?,
        });
        loads.push(Loads {
            force: r.vec3()?,
            torque: r.vec3()?,
        });
        reference.push(r.vec3()?);
        let mut ws = WallSlots::default();
        for i in 0..N_WALLS {
            let c = &mut ws.wall[i];
            c.history = r.vec3()?;
            c.force = r.vec3()?;
            c.tangential = r.vec3()?;
            c.overlap = r.f64()?;
        }
        walls.push(ws);
    }
    let np = r.len("pair", 1 << 32)?;
    let mut pairs = Vec::with_capacity(np);
    for _ in 0..np {
        let ij = r.u64()?;
        pairs.push(PairSlot {
            i: (ij & 0xffff_ffff) as u32,
            j: (ij >> 32) as u32,
            history: r.vec3()?,
            force: r.vec3()?,
            tangential: r.vec3()?,
            torque: r.vec3()?,
            overlap: r.f64()?,
        });
    }
    if r.at != body.len() {
        return Err(format!("{} trailing bytes", body.len() - r.at));
    }
    Ok(Checkpoint {
        position,
        snapshot: Snapshot {
            step,
            drive,
            kin,
            loads,
            walls,
            pairs,
            reference,
            builds,
        },
    })
}

/// Writes `c` to `path` atomically (temporary file, fsync, rename).
pub fn save(path: &Path, c: &Checkpoint) -> Result<()> {
    crate::io::run_dir::atomic_write(path, &encode(c))
}

/// Reads a checkpoint, naming the file in any error.
pub fn load(path: &Path) -> Result<Checkpoint> {
    let buf = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode(&buf).map_err(|what| Error::Format {
        path: path.to_path_buf(),
        what,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_damage_detection() {
        let kin = vec![Kinematics {
            x: Vector3::new(1.0, 0.55, 0.5),
            v: Vector3::new(1e-7, 0.0, -3e-9),
            omega: Vector3::y(),
        }];
        let mut ws = WallSlots::default();
        ws.wall[0].history = Vector3::new(1e-9, 0.0, 0.0);
        ws.wall[0].overlap = 1e-5;
        let snap = Snapshot {
            step: 123_456,
            drive: Drive::Tap {
                start_step: 100,
                amplitude: 0.5,
                omega: 2.0934,
                cycle_steps: 30014,
            },
            kin: kin.clone(),
            loads: vec![
                Loads {
                    force: Vector3::new(0.0, 0.0, 1e-3),
                    torque: Vector3::zeros()
                };
                1
            ],
            walls: vec![ws],
            pairs: Vec::new(),
            reference: vec![kin[0].x],
            builds: 7,
        };
        let c = Checkpoint {
            position: Position {
                taps_done: 5,
                gamma_index: 1,
                tap_in_gamma: 2,
            },
            snapshot: snap,
        };
        let bytes = encode(&c);
        assert_eq!(decode(&bytes).unwrap(), c);
        let mut bad = bytes.clone();
        bad[40] ^= 1;
        assert_eq!(decode(&bad).unwrap_err(), "checksum mismatch (file damaged)");
        assert_eq!(
            decode(&bytes[..bytes.len() - 3]).unwrap_err(),
            "checksum mismatch (file damaged)"
        );
        assert_eq!(
            decode(b"PAR1xxxxxxxxxxxxxxxx").unwrap_err(),
            "not a tapas checkpoint (bad magic)"
        );
    }
}
