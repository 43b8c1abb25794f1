//! Groups of packet lanes for the traversal kernels (module `packet`): four lanes as a glam
//! `Vec4` (SSE2 on x86-64, NEON on aarch64, scalar elsewhere), or eight as an AVX `__m256`
//! where the CPU has AVX2, chosen at run time (`packet::trace`). A group is only made with its
//! [`Lanes::Token`]: `()` for `Vec4`, an [`Avx2`] for `F8`, which only [`Avx2::detect`] gives
//! out, so safe code cannot run an AVX instruction on a CPU without AVX2. Both do the same IEEE
//! operations in the same order on every lane (Rust never contracts a multiply and an add
//! into an FMA, and AVX2 alone has none), and the AVX comparison predicates are those of the
//! SSE ones (ordered, or unordered for `≠`), so a lane's result is the same bits either way
//! (`render::tests`' `the_avx2_kernels_are_the_portable_ones_bit_for_bit`).

use std::ops::{Add, Div, Mul, Sub};

use glam::{BVec4A, Vec4};

/// `W` packet lanes of `f32`.
pub(crate) trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// Lanes per group.
    const W: usize;
    /// A per-lane mask.
    type Mask: Copy;
    /// What proves the CPU runs these lanes' instructions (needed to make a group).
    type Token: Copy;
    fn splat(t: Self::Token, x: f32) -> Self;
    /// The first `W` values of `s`.
    fn load(t: Self::Token, s: &[f32]) -> Self;
    /// Into the first `W` values of `s`.
    fn store(self, s: &mut [f32]);
    /// `minps` semantics: `self` where `self < o`, else `o` (glam's `Vec4::min`).
    fn min(self, o: Self) -> Self;
    /// `maxps` semantics (glam's `Vec4::max`).
    fn max(self, o: Self) -> Self;
    fn ge(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn lt(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    fn ne(self, o: Self) -> Self::Mask;
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane k's flag in bit k.
    fn bits(m: Self::Mask) -> u32;
    /// The mask of bits `b` (lane k set where bit k is).
    fn mask_of(t: Self::Token, b: u32) -> Self::Mask;
    /// `a` where `m` is set, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The smallest lane (of values without NaNs).
    fn min_element(self) -> f32;
}

impl Lanes for Vec4 {
    const W: usize = 4;
    type Mask = BVec4A;
    type Token = ();
    #[inline(always)]
    fn splat((): (), x: f32) -> Self {
        Vec4::splat(x)
    }
    #[inline(always)]
    fn load((): (), s: &[f32]) -> Self {
        Vec4::from_slice(s)
    }
    #[inline(always)]
    fn store(self, s: &mut [f32]) {
        self.write_to_slice(s)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Vec4::min(self, o)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Vec4::max(self, o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> BVec4A {
        self.cmpge(o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> BVec4A {
        self.cmple(o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> BVec4A {
        self.cmplt(o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> BVec4A {
        self.cmpeq(o)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> BVec4A {
        self.cmpne(o)
    }
    #[inline(always)]
    fn and(a: BVec4A, b: BVec4A) -> BVec4A {
        a & b
    }
    #[inline(always)]
    fn bits(m: BVec4A) -> u32 {
        m.bitmask()
    }
    #[inline(always)]
    fn mask_of((): (), b: u32) -> BVec4A {
        BVec4A::from_array([b & 1 != 0, b & 2 != 0, b & 4 != 0, b & 8 != 0])
    }
    #[inline(always)]
    fn select(m: BVec4A, a: Self, b: Self) -> Self {
        Vec4::select(m, a, b)
    }
    #[inline(always)]
    fn min_element(self) -> f32 {
        Vec4::min_element(self)
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use avx::{Avx2, F8};

#[cfg(target_arch = "x86_64")]
mod avx {
    //! Eight lanes as one `__m256`. Every method calls AVX/AVX2 intrinsics, which are sound
    //! only on a CPU with AVX2: an [`F8`] (and its mask [`M8`]) can only be made from an
    //! [`Avx2`] token, and the token only by [`Avx2::detect`], so an `F8` that exists proves the
    //! feature. These `#[inline(always)]` methods are inlined into the kernels' twins compiled
    //! with `#[target_feature(enable = "avx2")]`.

    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Sub};

    use super::Lanes;

    /// Proof that the CPU has AVX2 (and so AVX; the kernels use no FMA). The private field
    /// keeps it from being made but by [`Avx2::detect`].
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct Avx2(());

    impl Avx2 {
        /// The token where the CPU has AVX2 (detected once; cached by `std`), else `None`.
        #[inline(always)]
        pub(crate) fn detect() -> Option<Avx2> {
            std::arch::is_x86_feature_detected!("avx2").then_some(Avx2(()))
        }
    }

    /// Eight `f32` lanes (made only with an [`Avx2`], see the module docs).
    #[derive(Clone, Copy)]
    pub(crate) struct F8(__m256);

    /// A mask of eight lanes (made only from [`F8`]s or with an [`Avx2`]).
    #[derive(Clone, Copy)]
    pub(crate) struct M8(__m256);

    macro_rules! binary {
        ($trait:ident, $f:ident, $op:ident) => {
            impl $trait for F8 {
                type Output = F8;
                #[inline(always)]
                fn $f(self, o: F8) -> F8 {
                    // SAFETY: an F8 exists, so the CPU has AVX2 (module docs).
                    F8(unsafe { $op(self.0, o.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm256_add_ps);
    binary!(Sub, sub, _mm256_sub_ps);
    binary!(Mul, mul, _mm256_mul_ps);
    binary!(Div, div, _mm256_div_ps);

    impl Lanes for F8 {
        const W: usize = 8;
        type Mask = M8;
        type Token = Avx2;
        #[inline(always)]
        fn splat(_: Avx2, x: f32) -> Self {
            // SAFETY: the token proves the CPU has AVX2.
            F8(unsafe { _mm256_set1_ps(x) })
        }
        #[inline(always)]
        fn load(_: Avx2, s: &[f32]) -> Self {
            assert!(s.len() >= 8);
            // SAFETY: the token proves AVX2; `s` holds the 8 values read (checked above).
            F8(unsafe { _mm256_loadu_ps(s.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, s: &mut [f32]) {
            assert!(s.len() >= 8);
            // SAFETY: `self` exists, so AVX2 does; `s` holds the 8 values written (checked).
            unsafe { _mm256_storeu_ps(s.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn min(self, o: Self) -> Self {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            F8(unsafe { _mm256_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Self) -> Self {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            F8(unsafe { _mm256_max_ps(self.0, o.0) })
        }
        // SSE's `cmpps` predicates: ge/le/lt ordered (false on NaN), eq ordered, ne unordered.
        #[inline(always)]
        fn ge(self, o: Self) -> M8 {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            M8(unsafe { _mm256_cmp_ps::<_CMP_GE_OS>(self.0, o.0) })
        }
        #[inline(always)]
        fn le(self, o: Self) -> M8 {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            M8(unsafe { _mm256_cmp_ps::<_CMP_LE_OS>(self.0, o.0) })
        }
        #[inline(always)]
        fn lt(self, o: Self) -> M8 {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            M8(unsafe { _mm256_cmp_ps::<_CMP_LT_OS>(self.0, o.0) })
        }
        #[inline(always)]
        fn eq(self, o: Self) -> M8 {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            M8(unsafe { _mm256_cmp_ps::<_CMP_EQ_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn ne(self, o: Self) -> M8 {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            M8(unsafe { _mm256_cmp_ps::<_CMP_NEQ_UQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn and(a: M8, b: M8) -> M8 {
            // SAFETY: an M8 exists, so the CPU has AVX2.
            M8(unsafe { _mm256_and_ps(a.0, b.0) })
        }
        #[inline(always)]
        fn bits(m: M8) -> u32 {
            // SAFETY: an M8 exists, so the CPU has AVX2.
            unsafe { _mm256_movemask_ps(m.0) as u32 }
        }
        #[inline(always)]
        fn mask_of(_: Avx2, b: u32) -> M8 {
            // SAFETY: the token proves the CPU has AVX2.
            M8(unsafe {
                let lane_bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
                let set = _mm256_and_si256(_mm256_set1_epi32(b as i32), lane_bits);
                _mm256_castsi256_ps(_mm256_cmpeq_epi32(set, lane_bits))
            })
        }
        #[inline(always)]
        fn select(m: M8, a: Self, b: Self) -> Self {
            // SAFETY: an F8 exists, so the CPU has AVX2.
            F8(unsafe { _mm256_blendv_ps(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn min_element(self) -> f32 {
            let mut v = [0.0f32; 8];
            self.store(&mut v);
            v.iter()
                .fold(f32::INFINITY, |a, &b| if b < a { b } else { a })
        }
    }
}
