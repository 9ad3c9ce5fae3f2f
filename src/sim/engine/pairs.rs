//! Pair forces: the distance test over the listed pairs, then the contact law on the touching pairs
//! `LANES` at a time (`pair_lanes`: portable lanes, or the AVX2 kernel), the same bits as one at a time.

use super::pair_lanes::contact_lanes;
#[cfg(target_arch = "x86_64")]
use super::pair_lanes::contact_lanes_avx2;
use super::state::{Span, StepInputs};
use super::{Kinematics, SleepSlot};
use crate::sim::neighbor::PairSlot;
use crate::sim::params::DIAMETER;
use crate::sim::simd::lanes::LANES;
use crate::sim::simd::{avx2, with_avx2};

pub(super) const PAIR_CHUNK: usize = 512;

/// Contact forces of a run of pairs; returns the largest overlap.
pub(super) fn pair_kernel(
    pairs: &mut [PairSlot],
    kin: Span<Kinematics>,
    sl: Span<SleepSlot>,
    c: &StepInputs,
) -> f64 {
    // Pairs of sleeping grains are skipped only by a build of its own, so the plain loop stays as it was.
    if c.sleep.is_some() && c.skip_sleeping {
        pair_kernel_simd::<true>(pairs, kin, sl, c, true)
    } else {
        pair_kernel_simd::<false>(pairs, kin, sl, c, true)
    }
}

with_avx2! {
    fn pair_kernel_simd, pair_kernel_avx2 => pair_kernel_body<const SKIP_SLEEPING: bool>(
        pairs: &mut [PairSlot],
        kin: Span<Kinematics>,
        sl: Span<SleepSlot>,
        c: &StepInputs,
        use_avx2: bool,
    ) -> f64
}

/// Per block of pairs, two passes: the distance test over every listed pair (a contact that opened drops
/// its history), then the contact law on the touching pairs, `LANES` at a time (module `sim::simd::lanes`: the same
/// bits as one at a time). With sleeping grains, a pair of two sleeping grains keeps its slot: neither
/// moved, so the law would give the same force. `use_avx2`: the law may go through `contact_lanes_avx2`, which
/// it does when the CPU has AVX2; else (and with `use_avx2 = false`) through the portable `contact_lanes`.
#[inline(always)]
fn pair_kernel_body<const SKIP_SLEEPING: bool>(
    pairs: &mut [PairSlot],
    kin: Span<Kinematics>,
    sl: Span<SleepSlot>,
    c: &StepInputs,
    use_avx2: bool,
) -> f64 {
    let mut max_overlap = 0.0f64;
    let mut touching = [0u32; PAIR_CHUNK];
    // The one check: no caller can pick the AVX2 path on a CPU without it.
    let use_avx2 = use_avx2 && avx2();
    for block in pairs.chunks_mut(PAIR_CHUNK) {
        let mut nt = 0;
        for (k, p) in block.iter_mut().enumerate() {
            if SKIP_SLEEPING && sl[p.i as usize].asleep && sl[p.j as usize].asleep {
                continue;
            }
            let d = kin[p.i as usize].x - kin[p.j as usize].x;
            // Written as `pair_geometry` writes it, so a NaN distance counts as touching there and here.
            if d.norm_squared() >= DIAMETER * DIAMETER {
                p.separate();
            } else {
                touching[nt] = k as u32;
                nt += 1;
            }
        }
        for group in touching[..nt].chunks(LANES) {
            #[cfg(target_arch = "x86_64")]
            if use_avx2 {
                // SAFETY: `use_avx2` only when the CPU has AVX2 (checked above).
                max_overlap = max_overlap.max(unsafe { contact_lanes_avx2(block, group, kin, c) });
                continue;
            }
            max_overlap = max_overlap.max(contact_lanes(block, group, kin, c));
        }
    }
    max_overlap
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::{ContactInput, pair_geometry, torque};
    use crate::sim::engine::Engine;
    use crate::sim::pack::{DEFAULT_AREA_FRACTION, random_column};
    use crate::sim::params::MASS;
    use crate::sim::params::{Params, RADIUS};
    use nalgebra::Vector3;

    /// The one-at-a-time evaluation the lane kernel replaces: `pair_geometry`, `ContactLaw::force`, `torque`.
    fn scalar_pairs(pairs: &mut [PairSlot], kin: &[Kinematics], c: &StepInputs) {
        for p in pairs {
            let (a, b) = (&kin[p.i as usize], &kin[p.j as usize]);
            let Some((normal, overlap)) = pair_geometry(&a.x, &b.x, DIAMETER) else {
                p.separate();
                continue;
            };
            let input = ContactInput {
                normal,
                overlap,
                rel_velocity: a.v - b.v,
                omega_sum: a.omega + b.omega,
                m_eff: 0.5 * MASS,
            };
            let f = c.law.force(&input, &mut p.history, c.dt, c.update_history);
            p.force = f.normal + f.tangential;
            p.tangential = f.tangential;
            p.torque = torque(RADIUS, &normal, &f.tangential);
            assert_eq!(p.torque, f.torque, "the law's torque is −r n × F_t");
            p.overlap = overlap;
        }
    }

    fn bits(pairs: &[PairSlot]) -> Vec<u64> {
        let mut out = Vec::new();
        for p in pairs {
            for v in [p.history, p.force, p.tangential, p.torque] {
                out.extend(v.iter().map(|x| x.to_bits()));
            }
            out.push(p.overlap.to_bits());
        }
        out
    }

    #[test]
    fn lane_pair_kernel_has_the_bits_of_the_scalar_law() {
        let params = Params {
            width: 8.3,
            ..Params::default()
        };
        let pos = random_column(&params, 150, 3, DEFAULT_AREA_FRACTION).unwrap();
        let mut e = Engine::new(params, &pos, 1).unwrap();
        // A landed pour, stirred: contacts open, close, stick and slide.
        e.run(120_000).unwrap();
        for i in 0..e.len() {
            let s = (i as f64 * 0.618).fract() - 0.5;
            e.set_velocity(i, Vector3::new(s, 0.3 * s, -0.5 * s));
            e.set_angular_velocity(i, Vector3::new(2.0 * s, -3.0 * s, s));
        }
        e.run(300).unwrap();
        let kin = e.kin.clone();
        for update_history in [true, false] {
            let c = e.step_inputs(update_history);
            let mut expected = e.nlist.pairs.clone();
            scalar_pairs(&mut expected, &kin, &c);
            let touching = expected.iter().filter(|p| p.overlap > 0.0).count();
            let sliding = expected
                .iter()
                .filter(|p| {
                    let fnorm = (p.force - p.tangential).norm();
                    p.overlap > 0.0 && (p.tangential.norm() - c.law.mu * fnorm).abs() < 1e-9 * fnorm
                })
                .count();
            assert!(
                touching > 100 && sliding > 5,
                "{touching} touching, {sliding} sliding"
            );
            // The dispatched kernel (on a CPU with AVX2: `contact_lanes_avx2` on `Avx4` lanes) and the plain
            // build of the same body with the portable `contact_lanes` on `F4` lanes.
            let mut lanes = e.nlist.pairs.clone();
            pair_kernel(&mut lanes, Span::all(&kin), Span::all(&e.sleepers), &c);
            let mut plain = e.nlist.pairs.clone();
            pair_kernel_body::<false>(&mut plain, Span::all(&kin), Span::all(&e.sleepers), &c, false);
            assert!(
                bits(&lanes) == bits(&expected),
                "lane kernel differs from the scalar law"
            );
            assert!(
                bits(&plain) == bits(&expected),
                "plain build differs from the scalar law"
            );
        }
    }
}
