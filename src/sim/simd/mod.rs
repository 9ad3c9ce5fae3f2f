//! SIMD lanes: the lane types of the contact law (`lanes`), the macro that builds each engine kernel twice,
//! as it is and compiled with AVX2, chosen at run time, and the AVX2 check. The kernels themselves live in
//! `sim::engine`.

pub mod lanes;

/// Builds, around the `#[inline(always)]` kernel `$body`, the function `$name` that runs it compiled with
/// AVX2 (`$avx2`, chosen at run time; the check is cached) or as it is. Rust never fuses a multiply and an
/// add, so both give the same bits; with AVX2 the lanes of module `lanes` are one 256-bit instruction
/// each instead of two SSE2 ones.
macro_rules! with_avx2 {
    ($(#[$m:meta])* $vis:vis fn $name:ident, $avx2:ident => $body:ident<const $g:ident: bool>($($a:ident: $t:ty),* $(,)?) -> $r:ty) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name<const $g: bool>($($a: $t),*) -> $r {
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { $avx2::<$g>($($a),*) };
            }
            $body::<$g>($($a),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        fn $avx2<const $g: bool>($($a: $t),*) -> $r {
            $body::<$g>($($a),*)
        }
    };
}
pub(crate) use with_avx2;

/// Whether the CPU has AVX2 (the check is cached by the standard library).
#[inline(always)]
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}
