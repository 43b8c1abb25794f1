//! Out-of-place transposes: the half spectrum's rows and columns around the column FFTs
//! ([`transpose_into`], [`transpose_complex_from`]) and the pooling's image between its two
//! passes ([`transpose`]). One generic tiled loop ([`transpose_tiles`]), with AVX kernels for
//! whole blocks where the CPU has AVX; they only move values, so every path gives the same bits.

use std::ops::Range;

use realfft::num_complex::Complex;

/// `dst[r·dst_stride + c] = src[c·src_stride + offset + r]` for the rows `r ∈ rows` of `dst` and
/// the columns `c ∈ cols`, in 16 × 16 tiles with contiguous stores (a row segment of `dst` at a
/// time) and strided loads: the strided stores of the other order stalled on the store buffer
/// (`perf annotate`).
pub(crate) fn transpose_tiles<T: Copy>(
    src: &[T],
    src_stride: usize,
    offset: usize,
    dst: &mut [T],
    dst_stride: usize,
    cols: Range<usize>,
    rows: Range<usize>,
) {
    const TILE: usize = 16;
    for rb in rows.clone().step_by(TILE) {
        for cb in cols.clone().step_by(TILE) {
            let c1 = (cb + TILE).min(cols.end);
            for r in rb..(rb + TILE).min(rows.end) {
                let out = &mut dst[r * dst_stride + cb..r * dst_stride + c1];
                for (o, c) in out.iter_mut().zip(cb..c1) {
                    *o = src[c * src_stride + offset + r];
                }
            }
        }
    }
}

/// `dst[i·dst_stride + offset + j] = src[j·w + i]` for the `w × h` row-major `src`.
pub(crate) fn transpose_into<T: Copy>(
    src: &[T],
    w: usize,
    h: usize,
    dst: &mut [T],
    dst_stride: usize,
    offset: usize,
) {
    transpose_tiles(src, w, 0, &mut dst[offset..], dst_stride, 0..h, 0..w);
}

/// [`transpose_from`] for the spectrum's complex values: 4 × 4 blocks moved as AVX registers
/// (a `Complex<f32>` is 8 bytes, one `f64` lane: the classic 4 × 4 `f64` transpose, pure data
/// movement) where the CPU has AVX, the generic tiles elsewhere and at the edges. The same
/// values land in the same places either way.
pub(crate) fn transpose_complex_from(
    src: &[Complex<f32>],
    src_stride: usize,
    offset: usize,
    dst: &mut [Complex<f32>],
    w: usize,
    h: usize,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, the target feature's only requirement.
        unsafe { transpose_complex_from_avx(src, src_stride, offset, dst, w, h) };
        return;
    }
    transpose_from(src, src_stride, offset, dst, w, h)
}

/// [`transpose_complex_from`] with AVX: 4 × 4 blocks, then the generic loop for the last
/// columns and rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn transpose_complex_from_avx(
    src: &[Complex<f32>],
    src_stride: usize,
    offset: usize,
    dst: &mut [Complex<f32>],
    w: usize,
    h: usize,
) {
    use std::arch::x86_64::*;
    let columns = src.len() / src_stride.max(1);
    let (c4, h4) = (columns / 4 * 4, h / 4 * 4);
    // Every block reads src[(i + a)·src_stride + offset + j .. + 4] and writes
    // dst[(j + b)·w + i .. + 4] for i + 4 ≤ columns, j + 4 ≤ h: inside both slices (checked
    // once here, as the generic loop would index them).
    if c4 > 0 && h4 > 0 {
        assert!((c4 - 1) * src_stride + offset + h4 <= src.len());
        assert!((h4 - 1) * w + c4 <= dst.len());
    }
    let (s, d) = (src.as_ptr() as *const f64, dst.as_mut_ptr() as *mut f64);
    for j in (0..h4).step_by(4) {
        for i in (0..c4).step_by(4) {
            // SAFETY: in bounds (asserted above); unaligned loads and stores.
            unsafe {
                let row = |a: usize| _mm256_loadu_pd(s.add((i + a) * src_stride + offset + j));
                let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
                let t0 = _mm256_unpacklo_pd(r0, r1);
                let t1 = _mm256_unpackhi_pd(r0, r1);
                let t2 = _mm256_unpacklo_pd(r2, r3);
                let t3 = _mm256_unpackhi_pd(r2, r3);
                let out = |b: usize, v: __m256d| _mm256_storeu_pd(d.add((j + b) * w + i), v);
                out(0, _mm256_permute2f128_pd::<0x20>(t0, t2));
                out(1, _mm256_permute2f128_pd::<0x20>(t1, t3));
                out(2, _mm256_permute2f128_pd::<0x31>(t0, t2));
                out(3, _mm256_permute2f128_pd::<0x31>(t1, t3));
            }
        }
    }
    // The generic tiles for the columns right of the blocks (all rows), then for the rows
    // below them.
    if c4 < columns {
        transpose_from(
            &src[c4 * src_stride..],
            src_stride,
            offset,
            &mut dst[c4..],
            w,
            h,
        );
    }
    if h4 < h {
        let (src, below) = (&src[..c4 * src_stride], &mut dst[h4 * w..]);
        transpose_from(src, src_stride, offset + h4, below, w, h - h4);
    }
}

/// `dst[j·w + i] = src[i·src_stride + offset + j]` for the `src.len() / src_stride` columns `i`
/// of `src` and `j < h`: the inverse of [`transpose_into`] (of a block of its columns, with
/// `dst[j·w + i] = src[i·src_stride + offset + j]` for the `src.len() / src_stride` columns `i`
/// of `src` and `j < h`: the inverse of [`transpose_into`] (of a block of its columns, with
/// `dst` starting at the block's first column).
fn transpose_from<T: Copy>(
    src: &[T],
    src_stride: usize,
    offset: usize,
    dst: &mut [T],
    w: usize,
    h: usize,
) {
    let columns = src.len() / src_stride.max(1);
    transpose_tiles(src, src_stride, offset, dst, w, 0..columns, 0..h);
}

/// Out-of-place transpose of the `w × h` row-major `src` into `dst` (`h × w`): 8 × 8 blocks in
/// AVX registers where the CPU has AVX, the generic tiles elsewhere and for the last columns
/// and rows. Moves only, so both give the same bits.
pub(crate) fn transpose(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, the target feature's only requirement.
        unsafe { transpose_avx(src, dst, w, h) };
        return;
    }
    transpose_tiles(src, w, 0, dst, h, 0..h, 0..w);
}

/// [`transpose`] with AVX: 8 × 8 blocks (the classic unpack / shuffle / lane-permute
/// sequence), then the generic loop for the last columns and rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn transpose_avx(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    use std::arch::x86_64::*;
    let (w8, h8) = (w / 8 * 8, h / 8 * 8);
    // Every block reads src[(j + a)·w + i .. + 8] and writes dst[(i + b)·h + j .. + 8] for
    // i + 8 ≤ w, j + 8 ≤ h: inside both slices, checked once here.
    assert!(src.len() >= w * h && dst.len() >= w * h);
    let (s, d) = (src.as_ptr(), dst.as_mut_ptr());
    for j in (0..h8).step_by(8) {
        for i in (0..w8).step_by(8) {
            // SAFETY: in bounds (asserted above); unaligned loads and stores.
            unsafe {
                let row = |a: usize| _mm256_loadu_ps(s.add((j + a) * w + i));
                let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
                let (r4, r5, r6, r7) = (row(4), row(5), row(6), row(7));
                let t0 = _mm256_unpacklo_ps(r0, r1);
                let t1 = _mm256_unpackhi_ps(r0, r1);
                let t2 = _mm256_unpacklo_ps(r2, r3);
                let t3 = _mm256_unpackhi_ps(r2, r3);
                let t4 = _mm256_unpacklo_ps(r4, r5);
                let t5 = _mm256_unpackhi_ps(r4, r5);
                let t6 = _mm256_unpacklo_ps(r6, r7);
                let t7 = _mm256_unpackhi_ps(r6, r7);
                let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
                let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
                let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
                let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
                let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
                let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
                let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
                let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
                let out = |b: usize, v: __m256| _mm256_storeu_ps(d.add((i + b) * h + j), v);
                out(0, _mm256_permute2f128_ps::<0x20>(u0, u4));
                out(1, _mm256_permute2f128_ps::<0x20>(u1, u5));
                out(2, _mm256_permute2f128_ps::<0x20>(u2, u6));
                out(3, _mm256_permute2f128_ps::<0x20>(u3, u7));
                out(4, _mm256_permute2f128_ps::<0x31>(u0, u4));
                out(5, _mm256_permute2f128_ps::<0x31>(u1, u5));
                out(6, _mm256_permute2f128_ps::<0x31>(u2, u6));
                out(7, _mm256_permute2f128_ps::<0x31>(u3, u7));
            }
        }
    }
    // The columns right of the blocks (all rows), then the rows below them.
    transpose_tiles(src, w, 0, dst, h, 0..h, w8..w);
    transpose_tiles(src, w, 0, dst, h, h8..h, 0..w8);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX transpose of complex blocks moves every value where the generic one does, for
    /// block widths, heights and offsets that leave every remainder of its 4 × 4 blocks.
    #[test]
    fn the_complex_transpose_is_the_generic_one() {
        for (columns, ph, offset, h, w) in [
            (32, 40, 3, 33, 45),
            (7, 9, 0, 9, 7),
            (5, 12, 5, 6, 11),
            (8, 16, 2, 8, 11),
        ] {
            let src: Vec<Complex<f32>> = (0..columns * ph)
                .map(|k| Complex::new(k as f32, -(k as f32) - 0.5))
                .collect();
            // As short as the last row allows (the bake's blocks start mid-row).
            let len = (h - 1) * w + columns;
            let (mut a, mut b) = (vec![Complex::default(); len], vec![Complex::default(); len]);
            transpose_complex_from(&src, ph, offset, &mut a, w, h);
            transpose_from(&src, ph, offset, &mut b, w, h);
            assert_eq!(a, b, "{columns} × {ph}, offset {offset}, {h} rows");
            // Not vacuous: every row got its values.
            assert!(a[(h - 1) * w + columns - 1] != Complex::default());
        }
    }

    #[test]
    fn the_transpose_is_the_definition() {
        // Sizes below, at and past the 8 × 8 blocks, with both remainders.
        let mut seed = 5u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        for (w, h) in [(1, 1), (3, 8), (8, 8), (9, 17), (64, 40), (203, 117)] {
            let src: Vec<f32> = (0..w * h).map(|_| next()).collect();
            let mut dst = vec![f32::NAN; w * h];
            transpose(&src, &mut dst, w, h);
            for j in 0..h {
                for i in 0..w {
                    assert_eq!(
                        dst[i * h + j].to_bits(),
                        src[j * w + i].to_bits(),
                        "{w} × {h}"
                    );
                }
            }
            let mut generic = vec![f32::NAN; w * h];
            transpose_tiles(&src, w, 0, &mut generic, h, 0..h, 0..w);
            assert!(generic
                .iter()
                .zip(&dst)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
