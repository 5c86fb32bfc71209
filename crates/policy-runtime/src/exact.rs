//! [`ExactMlp`]: an exported policy's function in plain `f32` arithmetic, in one fixed order, so
//! that it gives the same bits on every CPU.
//!
//! tract (and numpy's BLAS) pick their matrix kernels by the CPU they run on (AVX-512, AVX2,
//! SSE…), and the kernels sum the products in different orders: the same weights give actions
//! that differ in the last bit from one machine to another. For running a policy that does not
//! matter; for a search that flies thousands of closed-loop copies and ranks them (slung's ES
//! stage, `slung_train.es`), a last-bit difference changes which copy crashes, and the search
//! goes elsewhere. `ExactMlp` defines the arithmetic instead of leaving it to a kernel:
//!
//! * the normalizer: `x_i = (obs_i - mean_i) / denom_i`;
//! * each linear layer: `y_o = (((0 + x_0 w_o0) + x_1 w_o1) + … + x_{n-1} w_o,n-1) + b_o`, the
//!   products summed in input order, each product and sum rounded to `f32` (no fused
//!   multiply-add);
//! * between layers (not after the last) ELU with alpha 1: `y` for `y > 0`, else `expm1(y)` from
//!   the [`libm`] crate (a port of musl's, plain arithmetic, no CPU dispatch).
//!
//! IEEE 754 rounds each of these operations exactly, so the result depends on nothing but the
//! inputs. The loops run over the outputs in the inner position (a row of the transposed
//! weights at a time), which the compiler vectorizes without changing any output's order of
//! summation.
//!
//! An `ExactMlp` holds one set of weights per **member** (a population of perturbed copies, or
//! just one), sharing the normalizer; each member runs its own rows of observations. Like the
//! rest of the crate it knows nothing of the simulator: sizes are plain numbers.
//!
//! # Example
//!
//! ```
//! use slung_policy_runtime::{ExactMlp, MemberLayer};
//!
//! // Two members of a 2 → 3 → 1 MLP; member 1 is member 0 with its output bias raised by 1.
//! let w0 = [0.5_f32, -1.0, 0.25, 2.0, -0.5, 1.0]; // (out 3, in 2), row-major, per member
//! let w1 = [1.0_f32, -1.0, 0.5];
//! let layers = vec![
//!     MemberLayer { inputs: 2, outputs: 3, weights: [w0, w0].concat(), biases: vec![0.0; 6] },
//!     MemberLayer { inputs: 3, outputs: 1, weights: [w1, w1].concat(), biases: vec![0.0, 1.0] },
//! ];
//! let mlp = ExactMlp::new(vec![0.0, 0.0], vec![1.0, 2.0], 2, layers)?;
//! let obs = [1.0_f32, 2.0, /* member 1: */ 1.0, 2.0]; // one row per member
//! let mut out = [0.0_f32; 2];
//! mlp.forward(&obs, 1, &mut out)?;
//! // x = (1, 1); hidden = (-0.5, 2.25, 0.5) -> ELU (expm1(-0.5), 2.25, 0.5)
//! let hidden0 = libm::expm1f(-0.5);
//! assert_eq!(out[0], ((0.0 + hidden0 * 1.0) + 2.25 * -1.0) + 0.5 * 0.5);
//! assert_eq!(out[1], out[0] + 1.0);
//! # Ok::<(), slung_policy_runtime::PolicyError>(())
//! ```

mod linear;

use crate::PolicyError;
use linear::linear;

/// One linear layer's weights for every member, as given to [`ExactMlp::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct MemberLayer {
    /// Inputs of the layer (the previous layer's outputs, or the observation size).
    pub inputs: usize,
    /// Outputs of the layer.
    pub outputs: usize,
    /// Weights `(members, outputs, inputs)`, row-major (torch's `Linear.weight` layout per
    /// member, stacked).
    pub weights: Vec<f32>,
    /// Biases `(members, outputs)`, row-major.
    pub biases: Vec<f32>,
}

/// A layer as evaluated: weights transposed to `(members, inputs, outputs)`.
#[derive(Debug, Clone)]
struct Layer {
    inputs: usize,
    outputs: usize,
    weights_t: Vec<f32>,
    biases: Vec<f32>,
}

/// An MLP policy (normalizer, linear layers, ELU between them) with one set of weights per
/// member, evaluated in the fixed-order `f32` arithmetic of the [module docs](self): the same
/// bits on every CPU. Immutable once built; `Send + Sync`.
#[derive(Debug, Clone)]
pub struct ExactMlp {
    members: usize,
    mean: Vec<f32>,
    denom: Vec<f32>,
    layers: Vec<Layer>,
    widest: usize,
}

/// Rows evaluated together: each weight row loaded once serves this many observation rows.
const BLOCK: usize = 4;

fn bad(message: String) -> PolicyError {
    PolicyError::BadWeights { message }
}

impl ExactMlp {
    /// Builds the MLP of `members` sets of `layers` (in order, at least one) behind the
    /// normalizer `(obs - mean) / denom` (each of the first layer's input size; `denom` > 0).
    ///
    /// # Errors
    ///
    /// [`PolicyError::BadWeights`] naming what is wrong: no member or no layer, a layer whose
    /// inputs are not the previous one's outputs, an array of the wrong length, a zero-sized
    /// layer, a non-finite mean or weight, a divisor that is not finite and positive.
    pub fn new(
        mean: Vec<f32>,
        denom: Vec<f32>,
        members: usize,
        layers: Vec<MemberLayer>,
    ) -> Result<ExactMlp, PolicyError> {
        if members == 0 {
            return Err(bad("no members".into()));
        }
        let Some(first) = layers.first() else {
            return Err(bad("no layers".into()));
        };
        let obs_dim = first.inputs;
        if mean.len() != obs_dim || denom.len() != obs_dim {
            return Err(bad(format!(
                "normalizer of {} means and {} divisors for a first layer of {obs_dim} inputs",
                mean.len(),
                denom.len()
            )));
        }
        if mean.iter().any(|m| !m.is_finite()) {
            return Err(bad("normalizer mean is not finite".into()));
        }
        if denom.iter().any(|d| !(d.is_finite() && *d > 0.0)) {
            return Err(bad("normalizer divisor is not finite and positive".into()));
        }
        let mut prev = obs_dim;
        let mut out = Vec::with_capacity(layers.len());
        for (k, l) in layers.into_iter().enumerate() {
            if l.inputs == 0 || l.outputs == 0 {
                return Err(bad(format!("layer {k} is {} x {}", l.outputs, l.inputs)));
            }
            if l.inputs != prev {
                return Err(bad(format!(
                    "layer {k} takes {} inputs, the previous layer gives {prev}",
                    l.inputs
                )));
            }
            let (n_w, n_b) = (members * l.outputs * l.inputs, members * l.outputs);
            if l.weights.len() != n_w || l.biases.len() != n_b {
                return Err(bad(format!(
                    "layer {k}: {} weights and {} biases, expected {n_w} and {n_b} \
                     ({members} members x {} outputs x {} inputs)",
                    l.weights.len(),
                    l.biases.len(),
                    l.outputs,
                    l.inputs
                )));
            }
            if l.weights.iter().chain(&l.biases).any(|v| !v.is_finite()) {
                return Err(bad(format!("layer {k} has a non-finite weight or bias")));
            }
            let mut weights_t = vec![0.0_f32; n_w];
            for p in 0..members {
                let src = &l.weights[p * l.outputs * l.inputs..(p + 1) * l.outputs * l.inputs];
                let dst = &mut weights_t[p * l.outputs * l.inputs..(p + 1) * l.outputs * l.inputs];
                for o in 0..l.outputs {
                    for i in 0..l.inputs {
                        dst[i * l.outputs + o] = src[o * l.inputs + i];
                    }
                }
            }
            prev = l.outputs;
            out.push(Layer {
                inputs: l.inputs,
                outputs: l.outputs,
                weights_t,
                biases: l.biases,
            });
        }
        let widest = out
            .iter()
            .map(|l| l.outputs)
            .max()
            .unwrap_or(0)
            .max(obs_dim);
        Ok(ExactMlp {
            members,
            mean,
            denom,
            layers: out,
            widest,
        })
    }

    /// Number of weight sets.
    pub fn members(&self) -> usize {
        self.members
    }

    /// Observation size (the first layer's inputs).
    pub fn obs_dim(&self) -> usize {
        self.mean.len()
    }

    /// Output size (the last layer's outputs).
    pub fn act_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs)
    }

    /// Evaluates `rows` observation rows per member: `obs` is `(members, rows, obs_dim)`
    /// row-major (member `p`'s rows first, then member `p + 1`'s), `out` receives
    /// `(members, rows, act_dim)`. Units are the caller's (a slung policy takes the task's
    /// observations and gives normalized actions in [-1, 1] before the env's clip).
    ///
    /// # Errors
    ///
    /// [`PolicyError::BadSliceLength`] if `obs` or `out` has the wrong length.
    pub fn forward(&self, obs: &[f32], rows: usize, out: &mut [f32]) -> Result<(), PolicyError> {
        let (n_obs, n_act) = (self.obs_dim(), self.act_dim());
        if obs.len() != self.members * rows * n_obs {
            return Err(PolicyError::BadSliceLength {
                what: "obs",
                len: obs.len(),
                expected: format!("{} members x {rows} rows x {n_obs}", self.members),
            });
        }
        if out.len() != self.members * rows * n_act {
            return Err(PolicyError::BadSliceLength {
                what: "actions",
                len: out.len(),
                expected: format!("{} members x {rows} rows x {n_act}", self.members),
            });
        }
        let mut a = vec![0.0_f32; BLOCK * self.widest];
        let mut b = vec![0.0_f32; BLOCK * self.widest];
        for p in 0..self.members {
            let mut r = 0;
            while r < rows {
                let n = BLOCK.min(rows - r);
                let src = &obs[(p * rows + r) * n_obs..(p * rows + r + n) * n_obs];
                let dst = &mut out[(p * rows + r) * n_act..(p * rows + r + n) * n_act];
                self.block(p, n, src, dst, &mut a, &mut b);
                r += n;
            }
        }
        Ok(())
    }

    /// `n` (≤ [`BLOCK`]) rows of member `p` through the network, using `a` and `b` as scratch.
    fn block(
        &self,
        p: usize,
        n: usize,
        obs: &[f32],
        out: &mut [f32],
        a: &mut [f32],
        b: &mut [f32],
    ) {
        let n_obs = self.obs_dim();
        for j in 0..n {
            let x = &mut a[j * self.widest..j * self.widest + n_obs];
            for i in 0..n_obs {
                x[i] = (obs[j * n_obs + i] - self.mean[i]) / self.denom[i];
            }
        }
        let (mut x, mut y) = (a, b);
        let last = self.layers.len() - 1;
        for (k, l) in self.layers.iter().enumerate() {
            let wt = &l.weights_t[p * l.inputs * l.outputs..(p + 1) * l.inputs * l.outputs];
            let bias = &l.biases[p * l.outputs..(p + 1) * l.outputs];
            linear(wt, l.inputs, l.outputs, n, self.widest, x, y);
            for j in 0..n {
                let row = &mut y[j * self.widest..j * self.widest + l.outputs];
                for (v, b) in row.iter_mut().zip(bias) {
                    *v += *b;
                    if k < last && *v <= 0.0 {
                        *v = libm::expm1f(*v);
                    }
                }
            }
            std::mem::swap(&mut x, &mut y);
        }
        let n_act = self.act_dim();
        for j in 0..n {
            out[j * n_act..(j + 1) * n_act]
                .copy_from_slice(&x[j * self.widest..j * self.widest + n_act]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random f32 in [-1, 1) (splitmix-style), no dependency needed.
    pub(super) fn values(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = s;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                ((z >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
            })
            .collect()
    }

    fn net(members: usize, sizes: &[usize], seed: u64) -> ExactMlp {
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(k, w)| MemberLayer {
                inputs: w[0],
                outputs: w[1],
                weights: values(members * w[0] * w[1], seed + 2 * k as u64),
                biases: values(members * w[1], seed + 2 * k as u64 + 1),
            })
            .collect();
        let denom = values(sizes[0], seed + 100)
            .iter()
            .map(|v| 1.5 + v)
            .collect();
        ExactMlp::new(values(sizes[0], seed + 99), denom, members, layers).unwrap()
    }

    /// The plain definition, one output at a time: what the blocked loops must equal bit for bit.
    fn reference(m: &ExactMlp, p: usize, obs: &[f32]) -> Vec<f32> {
        let mut x: Vec<f32> = obs
            .iter()
            .zip(&m.mean)
            .zip(&m.denom)
            .map(|((o, mu), d)| (o - mu) / d)
            .collect();
        for (k, l) in m.layers.iter().enumerate() {
            let mut y = vec![0.0_f32; l.outputs];
            for o in 0..l.outputs {
                let mut acc = 0.0_f32;
                for i in 0..l.inputs {
                    acc += x[i] * l.weights_t[p * l.inputs * l.outputs + i * l.outputs + o];
                }
                acc += l.biases[p * l.outputs + o];
                y[o] = if k + 1 < m.layers.len() && acc <= 0.0 {
                    libm::expm1f(acc)
                } else {
                    acc
                };
            }
            x = y;
        }
        x
    }

    #[test]
    fn blocked_evaluation_equals_the_definition_bit_for_bit() {
        let m = net(3, &[13, 32, 17, 4], 7);
        for rows in [1, 3, 4, 6, 9] {
            let obs: Vec<f32> = values(3 * rows * 13, rows as u64)
                .iter()
                .map(|v| 3.0 * v)
                .collect();
            let mut out = vec![0.0_f32; 3 * rows * 4];
            m.forward(&obs, rows, &mut out).unwrap();
            for p in 0..3 {
                for r in 0..rows {
                    let at = (p * rows + r) * 13;
                    let want = reference(&m, p, &obs[at..at + 13]);
                    let got = &out[(p * rows + r) * 4..(p * rows + r + 1) * 4];
                    assert_eq!(
                        got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        "member {p}, row {r} of {rows}"
                    );
                }
            }
        }
    }

    #[test]
    fn members_run_their_own_weights_on_their_own_rows() {
        // Member 1 of a two-member net equals a one-member net holding member 1's weights.
        let two = net(2, &[5, 8, 3], 11);
        let one_layers = two
            .layers
            .iter()
            .map(|l| {
                let n = l.inputs * l.outputs;
                let mut w = vec![0.0_f32; n];
                for i in 0..l.inputs {
                    for o in 0..l.outputs {
                        w[o * l.inputs + i] = l.weights_t[n + i * l.outputs + o];
                    }
                }
                MemberLayer {
                    inputs: l.inputs,
                    outputs: l.outputs,
                    weights: w,
                    biases: l.biases[l.outputs..].to_vec(),
                }
            })
            .collect();
        let one = ExactMlp::new(two.mean.clone(), two.denom.clone(), 1, one_layers).unwrap();
        let obs = values(2 * 5 * 5, 3);
        let mut out2 = vec![0.0_f32; 2 * 5 * 3];
        two.forward(&obs, 5, &mut out2).unwrap();
        let mut out1 = vec![0.0_f32; 5 * 3];
        one.forward(&obs[25..], 5, &mut out1).unwrap();
        assert_eq!(out1, out2[15..]);
        assert_ne!(
            out2[..15],
            out2[15..],
            "different weights, different actions"
        );
    }

    #[test]
    fn bad_weights_and_slices_are_refused_by_name() {
        let l = |inputs, outputs, nw, nb| MemberLayer {
            inputs,
            outputs,
            weights: vec![0.1; nw],
            biases: vec![0.0; nb],
        };
        let err = |r: Result<ExactMlp, PolicyError>| r.unwrap_err().to_string();
        assert!(err(ExactMlp::new(
            vec![0.0; 2],
            vec![1.0; 2],
            1,
            vec![l(2, 3, 6, 3), l(4, 1, 4, 1)]
        ))
        .contains("layer 1 takes 4 inputs, the previous layer gives 3"));
        assert!(err(ExactMlp::new(
            vec![0.0; 2],
            vec![1.0; 2],
            2,
            vec![l(2, 3, 6, 3)]
        ))
        .contains("layer 0: 6 weights"));
        assert!(err(ExactMlp::new(
            vec![0.0; 3],
            vec![1.0; 2],
            1,
            vec![l(2, 3, 6, 3)]
        ))
        .contains("normalizer"));
        assert!(err(ExactMlp::new(
            vec![0.0; 2],
            vec![1.0, 0.0],
            1,
            vec![l(2, 3, 6, 3)]
        ))
        .contains("positive"));
        assert!(err(ExactMlp::new(vec![0.0; 2], vec![1.0; 2], 0, vec![])).contains("no members"));
        let mut nan = l(2, 3, 6, 3);
        nan.weights[4] = f32::NAN;
        assert!(err(ExactMlp::new(vec![0.0; 2], vec![1.0; 2], 1, vec![nan])).contains("non-finite"));
        let m = ExactMlp::new(vec![0.0; 2], vec![1.0; 2], 1, vec![l(2, 3, 6, 3)]).unwrap();
        let mut out = vec![0.0; 3];
        assert!(m
            .forward(&[0.0; 3], 1, &mut out)
            .unwrap_err()
            .to_string()
            .contains("obs"));
        let mut long = vec![0.0; 4];
        assert!(m
            .forward(&[0.0; 2], 1, &mut long)
            .unwrap_err()
            .to_string()
            .contains("actions"));
    }
}
