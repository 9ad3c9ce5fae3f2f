//! The contact law of up to `LANES` touching pairs side by side: the pair law on lanes, fed by portable
//! gathers (`contact_lanes`) or by AVX2 loads and transposes (`contact_lanes_avx2`, x86-64), the same bits
//! either way and the same as one pair at a time.

use super::Kinematics;
use super::state::{Span, StepInputs};
use crate::sim::neighbor::PairSlot;
use crate::sim::params::{DIAMETER, MASS};
#[cfg(target_arch = "x86_64")]
use crate::sim::simd::lanes::Avx4;
use crate::sim::simd::lanes::{LANES, Real, V3};

// The 4-wide loads and stores of `contact_lanes_avx2` rely on these layouts (both `repr(C)`).
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(offset_of!(Kinematics, v) == 24 && offset_of!(Kinematics, omega) == 48);
    assert!(size_of::<Kinematics>() == 72);
    assert!(offset_of!(PairSlot, force) == 8 && offset_of!(PairSlot, torque) == 32);
    assert!(offset_of!(PairSlot, overlap) == 56 && offset_of!(PairSlot, history) == 64);
    assert!(offset_of!(PairSlot, tangential) == 88 && size_of::<PairSlot>() == 128);
};

/// The law of a pair from d = x_i − x_j, v_i − v_j, ω_i + ω_j and the history ξ (updated): the force,
/// its tangential part and the torque on i, and the overlap; as `pair_geometry` and `ContactLaw::force`
/// compute them, for one pair or several in lanes.
#[inline(always)]
pub(super) fn pair_law<R: Real>(
    d: V3<R>,
    rel: V3<R>,
    omega_sum: V3<R>,
    hist: &mut V3<R>,
    c: &StepInputs,
) -> (V3<R>, V3<R>, V3<R>, R) {
    // As `pair_geometry`: n = d (1/r), δ = d − r.
    let r = d.norm_squared().sqrt();
    let n = d * (R::splat(1.0) / r);
    let overlap = R::splat(DIAMETER) - r;
    let m_eff = R::splat(0.5 * MASS);
    let (fn_vec, ft, tq) =
        c.law
            .hooke_history(n, overlap, rel, omega_sum, m_eff, hist, c.dt, c.update_history);
    (fn_vec + ft, ft, tq, overlap)
}

/// The contact law for up to `LANES` touching pairs `group` (indices into `block`) side by side; a short
/// group repeats its first pair in the spare lanes, whose results are dropped. Returns the largest overlap.
#[inline(always)]
pub(super) fn contact_lanes(
    block: &mut [PairSlot],
    group: &[u32],
    kin: Span<Kinematics>,
    c: &StepInputs,
) -> f64 {
    let (mut d, mut rel, mut omega_sum, mut hist) = (V3::zeros(), V3::zeros(), V3::zeros(), V3::zeros());
    for l in 0..LANES {
        let p = &block[group[if l < group.len() { l } else { 0 }] as usize];
        let (a, b) = (&kin[p.i as usize], &kin[p.j as usize]);
        d.set_lane(l, &(a.x - b.x));
        rel.set_lane(l, &(a.v - b.v));
        omega_sum.set_lane(l, &(a.omega + b.omega));
        hist.set_lane(l, &p.history);
    }
    let (force, ft, tq, overlap) = pair_law(d, rel, omega_sum, &mut hist, c);
    let mut max_overlap = 0.0f64;
    for (l, &k) in group.iter().enumerate() {
        let p = &mut block[k as usize];
        p.history = hist.lane(l);
        p.force = force.lane(l);
        p.tangential = ft.lane(l);
        p.torque = tq.lane(l);
        p.overlap = overlap.0[l];
        max_overlap = max_overlap.max(overlap.0[l]);
    }
    max_overlap
}

/// `contact_lanes` with AVX2: each 3-vector is one 4-wide load (the next field's first component rides
/// along in the fourth lane and is dropped), the differences and sums are taken 4 components at a time, a
/// 4 × 4 transpose puts the pairs in lanes, and the law runs on `Avx4`; the results go back by transposes
/// into 4-wide stores of each pair's 13 contiguous fields. The same IEEE operations per component as the
/// scalar law, so the same bits.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn contact_lanes_avx2(
    block: &mut [PairSlot],
    group: &[u32],
    kin: Span<Kinematics>,
    c: &StepInputs,
) -> f64 {
    use std::arch::x86_64::*;
    /// Rows r0..r3 ↔ columns: lane l of output k is component k of row l.
    #[inline(always)]
    fn transpose(r: [__m256d; 4]) -> [__m256d; 4] {
        // SAFETY: AVX is enabled in the one caller (`target_feature` above).
        unsafe {
            let (t0, t1) = (_mm256_unpacklo_pd(r[0], r[1]), _mm256_unpackhi_pd(r[0], r[1]));
            let (t2, t3) = (_mm256_unpacklo_pd(r[2], r[3]), _mm256_unpackhi_pd(r[2], r[3]));
            [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
            ]
        }
    }
    let v3 = |c: [__m256d; 4], k: usize| V3::new(Avx4(c[k]), Avx4(c[k + 1]), Avx4(c[k + 2]));
    let zero = _mm256_setzero_pd();
    let (mut d, mut rel, mut omega_sum, mut hist) = ([zero; 4], [zero; 4], [zero; 4], [zero; 4]);
    for l in 0..LANES {
        let p = &block[group[if l < group.len() { l } else { 0 }] as usize];
        let (a, b) = (&kin[p.i as usize], &kin[p.j as usize]);
        // SAFETY: `Kinematics` and `PairSlot` are `repr(C)` with x followed by v, v by w and `history` by
        // `tangential`, so every 4-wide load stays inside its struct; the one for ω starts at v.z.
        unsafe {
            let (pa, pb) = (
                (a as *const Kinematics).cast::<f64>(),
                (b as *const Kinematics).cast::<f64>(),
            );
            let load = |q: *const f64| _mm256_loadu_pd(q);
            d[l] = _mm256_sub_pd(load(pa), load(pb));
            rel[l] = _mm256_sub_pd(load(pa.add(3)), load(pb.add(3)));
            omega_sum[l] = _mm256_add_pd(load(pa.add(5)), load(pb.add(5)));
            hist[l] = load((p as *const PairSlot).cast::<f64>().add(8));
        }
    }
    let mut h = v3(transpose(hist), 0);
    let (force, ft, tq, overlap) = pair_law(
        v3(transpose(d), 0),
        v3(transpose(rel), 0),
        v3(transpose(omega_sum), 1),
        &mut h,
        c,
    );
    // Each pair's force, torque, overlap, history and tangential force are 13 contiguous f64 (`repr(C)`,
    // f64 words 1 to 13): three transposes give the first 12 as rows of 4, stored whole, and the last alone.
    let rows = [
        transpose([force.x.0, force.y.0, force.z.0, tq.x.0]),
        transpose([tq.y.0, tq.z.0, overlap.0, h.x.0]),
        transpose([h.y.0, h.z.0, ft.x.0, ft.y.0]),
    ];
    let (ov, ft_z) = (overlap.to_array(), ft.z.to_array());
    let mut max_overlap = 0.0f64;
    for (l, &k) in group.iter().enumerate() {
        let p = &mut block[k as usize];
        // SAFETY: as the loads above; the three stores cover words 1 to 12 of the 16 of the slot.
        unsafe {
            let base = (p as *mut PairSlot).cast::<f64>().add(1);
            _mm256_storeu_pd(base, rows[0][l]);
            _mm256_storeu_pd(base.add(4), rows[1][l]);
            _mm256_storeu_pd(base.add(8), rows[2][l]);
        }
        p.tangential.z = ft_z[l];
        max_overlap = max_overlap.max(ov[l]);
    }
    max_overlap
}
