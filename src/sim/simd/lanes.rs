//! Arithmetic on one contact (`f64`) or on `LANES` contacts side by side (`F4`), so one expression of the
//! contact law serves both the scalar paths and the vectorised pair kernel.
//!
//! `F4` is four `f64` lanes whose operations are element-wise loops the compiler turns into SIMD
//! instructions (two SSE2 or one AVX2 instruction each). Every lane does exactly the IEEE operations the
//! scalar code does, in the same order (Rust never fuses a multiply and an add on its own), so a lane's
//! result has the same bits as the scalar result: vectorising changes speed, not trajectories.

use std::ops::{Add, Div, Mul, Neg, Sub};

use nalgebra::Vector3;

/// Contacts evaluated side by side in the pair kernel.
pub const LANES: usize = 4;

/// A real number, or several in lanes.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Result of a comparison, per lane.
    type Mask: Copy;
    /// The value `x` in every lane.
    fn splat(x: f64) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// self > other, per lane.
    fn gt(self, other: Self) -> Self::Mask;
    /// Whether any lane of `m` is set.
    fn any(m: Self::Mask) -> bool;
    /// `a` where `m` is set, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}

/// Four lanes of `f64`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(align(32))]
pub struct F4(pub [f64; LANES]);

macro_rules! lane_op {
    ($tr:ident, $m:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $m(self, o: F4) -> F4 {
                F4(std::array::from_fn(|l| self.0[l] $op o.0[l]))
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(self.0.map(|x| -x))
    }
}

impl Real for F4 {
    type Mask = [bool; LANES];
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F4([x; LANES])
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F4(self.0.map(f64::abs))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; LANES] {
        std::array::from_fn(|l| self.0[l] > o.0[l])
    }
    #[inline(always)]
    fn any(m: [bool; LANES]) -> bool {
        m.iter().any(|&b| b)
    }
    #[inline(always)]
    fn select(m: [bool; LANES], a: Self, b: Self) -> Self {
        F4(std::array::from_fn(|l| if m[l] { a.0[l] } else { b.0[l] }))
    }
}

/// Four `f64` lanes in one AVX register, for the AVX2 build of the pair kernel: one instruction per
/// operation, where LLVM splits the loops of `F4` into a mix of 2-wide, scalar and shuffle instructions.
/// Each operation is the IEEE operation of the scalar code (negation and |x| flip or clear the sign bit, as
/// for `f64`), so the bits are the same.
///
/// Only code compiled with AVX2 enabled and run after checking that the CPU has it may use this type: its
/// operations are AVX instructions (the pair kernel's `contact_lanes_avx2` is the one user).
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub struct Avx4(pub std::arch::x86_64::__m256d);

#[cfg(target_arch = "x86_64")]
mod avx {
    // SAFETY (every `unsafe` block of this module): AVX instructions on `Avx4`, whose only user runs with
    // AVX2 checked and enabled (see `Avx4`).
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    use super::{Avx4, Real};

    macro_rules! avx_op {
        ($tr:ident, $m:ident, $intr:ident) => {
            impl $tr for Avx4 {
                type Output = Avx4;
                #[inline(always)]
                fn $m(self, o: Avx4) -> Avx4 {
                    unsafe { Avx4($intr(self.0, o.0)) }
                }
            }
        };
    }
    avx_op!(Add, add, _mm256_add_pd);
    avx_op!(Sub, sub, _mm256_sub_pd);
    avx_op!(Mul, mul, _mm256_mul_pd);
    avx_op!(Div, div, _mm256_div_pd);

    impl Neg for Avx4 {
        type Output = Avx4;
        #[inline(always)]
        fn neg(self) -> Avx4 {
            unsafe { Avx4(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))) }
        }
    }

    impl Real for Avx4 {
        type Mask = __m256d;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            unsafe { Avx4(_mm256_set1_pd(x)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { Avx4(_mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0)) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { Avx4(_mm256_sqrt_pd(self.0)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __m256d {
            // Ordered: false where either is NaN, as `>` on f64.
            unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) }
        }
        #[inline(always)]
        fn any(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) != 0 }
        }
        #[inline(always)]
        fn select(m: __m256d, a: Self, b: Self) -> Self {
            unsafe { Avx4(_mm256_blendv_pd(b.0, a.0, m)) }
        }
    }

    impl Avx4 {
        /// The lanes as an array.
        #[inline(always)]
        pub fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
    }
}

/// A 3-vector of `R`; its products are nalgebra's, operation for operation (dot = (x x' + y y') + z z',
/// cross = (y z' − z y', z x' − x z', x y' − y x')), so the scalar instance reproduces `Vector3` bits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3<R> {
    /// x component.
    pub x: R,
    /// y component.
    pub y: R,
    /// z component.
    pub z: R,
}

impl<R: Real> V3<R> {
    /// (x, y, z).
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        V3 { x, y, z }
    }
    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        V3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Squared length.
    #[inline(always)]
    pub fn norm_squared(self) -> R {
        self.dot(self)
    }
    /// Per lane: `a` where `m` is set, else `b`.
    #[inline(always)]
    pub fn select(m: R::Mask, a: Self, b: Self) -> Self {
        V3::new(
            R::select(m, a.x, b.x),
            R::select(m, a.y, b.y),
            R::select(m, a.z, b.z),
        )
    }
}

impl<R: Real> Add for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<R: Real> Sub for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<R: Real> Mul<R> for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: R) -> Self {
        V3::new(self.x * s, self.y * s, self.z * s)
    }
}
impl<R: Real> Div<R> for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn div(self, s: R) -> Self {
        V3::new(self.x / s, self.y / s, self.z / s)
    }
}
impl<R: Real> Neg for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        V3::new(-self.x, -self.y, -self.z)
    }
}

impl From<Vector3<f64>> for V3<f64> {
    #[inline(always)]
    fn from(v: Vector3<f64>) -> Self {
        V3::new(v.x, v.y, v.z)
    }
}
impl From<V3<f64>> for Vector3<f64> {
    #[inline(always)]
    fn from(v: V3<f64>) -> Self {
        Vector3::new(v.x, v.y, v.z)
    }
}

impl V3<F4> {
    /// Lane `l` as a vector.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vector3<f64> {
        Vector3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
    /// Sets lane `l` to `v`.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, v: &Vector3<f64>) {
        self.x.0[l] = v.x;
        self.y.0[l] = v.y;
        self.z.0[l] = v.z;
    }
    /// All lanes zero.
    #[inline(always)]
    pub fn zeros() -> Self {
        let z = F4::splat(0.0);
        V3::new(z, z, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_products_match_nalgebra_bits() {
        // Values whose sums round, so a different association would show in the last bits.
        let a = Vector3::new(0.1, -1.0 / 3.0, 7.0e-9);
        let b = Vector3::new(2.0 / 7.0, 0.3, -1.0e8);
        let (va, vb) = (V3::from(a), V3::from(b));
        assert_eq!(va.dot(vb).to_bits(), a.dot(&b).to_bits());
        assert_eq!(va.norm_squared().to_bits(), a.norm_squared().to_bits());
        let c: Vector3<f64> = va.cross(vb).into();
        let d = a.cross(&b);
        for k in 0..3 {
            assert_eq!(c[k].to_bits(), d[k].to_bits());
        }
        let q: Vector3<f64> = (va / 3.0).into();
        assert_eq!(q, a / 3.0);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_lanes_have_the_bits_of_f64() {
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        let a = [0.1, -1.0 / 3.0, f64::NAN, -0.0];
        let b = [2.0 / 7.0, 0.3, 1.0, 5e-324];
        let (va, vb) = (
            Avx4(unsafe { std::arch::x86_64::_mm256_loadu_pd(a.as_ptr()) }),
            Avx4(unsafe { std::arch::x86_64::_mm256_loadu_pd(b.as_ptr()) }),
        );
        let bits = |v: Avx4| v.to_array().map(f64::to_bits);
        let each = |f: fn(f64, f64) -> f64| std::array::from_fn::<u64, 4, _>(|l| f(a[l], b[l]).to_bits());
        assert_eq!(bits(va + vb), each(|x, y| x + y));
        assert_eq!(bits(va - vb), each(|x, y| x - y));
        assert_eq!(bits(va * vb), each(|x, y| x * y));
        assert_eq!(bits(va / vb), each(|x, y| x / y));
        assert_eq!(bits(-va), each(|x, _| -x));
        assert_eq!(bits(va.abs()), each(|x, _| x.abs()));
        assert_eq!(bits(vb.sqrt()), each(|_, y| y.sqrt()));
        let m = va.gt(vb);
        let picked = Avx4::select(m, va, vb);
        assert_eq!(bits(picked), each(|x, y| if x > y { x } else { y }));
        assert!(Avx4::any(m) == a.iter().zip(&b).any(|(x, y)| x > y));
        assert!(!Avx4::any(Avx4::splat(1.0).gt(Avx4::splat(2.0))));
    }

    #[test]
    fn lanes_select_and_compare_per_lane() {
        let a = F4([1.0, -2.0, 3.0, f64::NAN]);
        let b = F4([0.5, 0.0, 4.0, 1.0]);
        let m = a.gt(b);
        assert_eq!(m, [true, false, false, false]);
        assert!(F4::any(m) && !F4::any([false; LANES]));
        assert_eq!(F4::select(m, a, b).0, [1.0, 0.0, 4.0, 1.0]);
        assert_eq!(a.abs().0[1], 2.0);
        assert_eq!(F4([4.0, 9.0, 2.0, 0.0]).sqrt().0[..2], [2.0, 3.0]);
    }
}
