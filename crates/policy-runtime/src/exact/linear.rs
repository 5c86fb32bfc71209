//! The one kernel of [`ExactMlp`](super::ExactMlp): a linear layer's products summed in input
//! order, each product and sum rounded to `f32`, for up to [`BLOCK`] rows at a time, compiled
//! for the widest vector instructions the CPU has without changing any output's order of
//! summation.

use super::BLOCK;

/// [`linear_in_order`] with the widest vector instructions the CPU has: AVX2 where detected
/// (at run time), else the baseline (SSE2 on x86-64). Only the vector width differs: each output
/// is still summed in input order with separate multiplies and adds (no FMA is enabled, and Rust
/// never fuses them), so both give the same bits.
pub(super) fn linear(
    wt: &[f32],
    inputs: usize,
    outputs: usize,
    n: usize,
    stride: usize,
    x: &[f32],
    y: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked just above).
            unsafe { linear_avx2(wt, inputs, outputs, n, stride, x, y) };
            return;
        }
    }
    linear_in_order(wt, inputs, outputs, n, stride, x, y);
}

/// [`linear_in_order`] compiled for AVX2 (without FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn linear_avx2(
    wt: &[f32],
    inputs: usize,
    outputs: usize,
    n: usize,
    stride: usize,
    x: &[f32],
    y: &mut [f32],
) {
    linear_in_order(wt, inputs, outputs, n, stride, x, y);
}

/// `y[j][o] = Σ_i x[j][i] · wt[i][o]` for the `n` rows `j` (stride `stride` in `x` and `y`),
/// summed in input order from 0. Rows go four at a time so that a row of `wt` is read once
/// for all of them; the inner loop over `o` keeps each output's sum in order.
#[inline(always)]
fn linear_in_order(
    wt: &[f32],
    inputs: usize,
    outputs: usize,
    n: usize,
    stride: usize,
    x: &[f32],
    y: &mut [f32],
) {
    for j in 0..n {
        y[j * stride..j * stride + outputs].fill(0.0);
    }
    if n == BLOCK {
        let (y0, rest) = y.split_at_mut(stride);
        let (y1, rest) = rest.split_at_mut(stride);
        let (y2, y3) = rest.split_at_mut(stride);
        let (y0, y1, y2, y3) = (
            &mut y0[..outputs],
            &mut y1[..outputs],
            &mut y2[..outputs],
            &mut y3[..outputs],
        );
        for i in 0..inputs {
            let w = &wt[i * outputs..(i + 1) * outputs];
            let (x0, x1, x2, x3) = (x[i], x[stride + i], x[2 * stride + i], x[3 * stride + i]);
            for o in 0..outputs {
                let wo = w[o];
                y0[o] += x0 * wo;
                y1[o] += x1 * wo;
                y2[o] += x2 * wo;
                y3[o] += x3 * wo;
            }
        }
    } else {
        for j in 0..n {
            let yj = &mut y[j * stride..j * stride + outputs];
            for i in 0..inputs {
                let w = &wt[i * outputs..(i + 1) * outputs];
                let xi = x[j * stride + i];
                for o in 0..outputs {
                    yj[o] += xi * w[o];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exact::tests::values;

    #[test]
    fn every_kernel_the_cpu_picks_gives_the_baseline_kernels_bits() {
        // `linear` dispatches by CPU (AVX2 or the baseline); the result must not depend on it.
        let (inputs, outputs, stride) = (37, 45, 48);
        let wt = values(inputs * outputs, 5);
        let x: Vec<f32> = values(BLOCK * stride, 6).iter().map(|v| 4.0 * v).collect();
        for n in [1, 2, BLOCK] {
            let mut dispatched = vec![0.0_f32; BLOCK * stride];
            let mut baseline = vec![0.0_f32; BLOCK * stride];
            linear(&wt, inputs, outputs, n, stride, &x, &mut dispatched);
            linear_in_order(&wt, inputs, outputs, n, stride, &x, &mut baseline);
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&dispatched), bits(&baseline), "{n} rows");
        }
    }
}
