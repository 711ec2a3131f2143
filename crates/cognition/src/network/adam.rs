//! Adam, written as tensor operations so that its whole state (the two moments and
//! the step count the network keeps) can be saved and restored exactly.

use super::mlp::Mlp;
use candle_core::{Result, Tensor};

/// Adam's β1 (Kingma & Ba's default).
pub const BETA1: f32 = 0.9;
/// Adam's β2 (Kingma & Ba's default).
pub const BETA2: f32 = 0.999;
/// Adam's ε (Kingma & Ba's default).
pub const EPSILON: f32 = 1e-8;

/// Adam's first and second moments, one tensor per parameter.
#[derive(Debug, Clone)]
pub struct Adam {
    /// First moment (mean of the gradients).
    pub m: Mlp,
    /// Second moment (mean of the squared gradients).
    pub v: Mlp,
}

impl Adam {
    /// Zero moments for a network with layer sizes `sizes`.
    pub fn new(sizes: &[usize]) -> Result<Self> {
        Ok(Self {
            m: Mlp::zeros(sizes)?,
            v: Mlp::zeros(sizes)?,
        })
    }

    /// Widens the moments of the output layer with zeros, as the network grows.
    pub fn grow_outputs(&mut self, outputs: usize) -> Result<()> {
        self.m.grow_outputs(outputs)?;
        self.v.grow_outputs(outputs)
    }

    /// One update of `params` with `grads` as Adam's step `t` (1 first, bias
    /// correction included); returns the new parameters.
    pub fn step(
        &mut self,
        params: &[Tensor],
        grads: &[Tensor],
        t: u64,
        learning_rate: f32,
    ) -> Result<Vec<Tensor>> {
        // The corrections in f64, then rounded once, as every other scalar is.
        let c1 = 1.0 / (1.0 - f64::from(BETA1).powf(t as f64));
        let c2 = 1.0 / (1.0 - f64::from(BETA2).powf(t as f64));
        let (mut ms, mut vs, mut out) = (Vec::new(), Vec::new(), Vec::new());
        for (k, (p, g)) in params.iter().zip(grads).enumerate() {
            // The gradient carries its graph: detached, the moments keep only values,
            // not a chain of every earlier step (a stack overflow when it is dropped).
            let g = g.detach();
            let m = (self.m.params()[k].affine(BETA1.into(), 0.0)?
                + g.affine((1.0 - BETA1).into(), 0.0)?)?;
            let v = (self.v.params()[k].affine(BETA2.into(), 0.0)?
                + g.sqr()?.affine((1.0 - BETA2).into(), 0.0)?)?;
            let denom = v.affine(c2, 0.0)?.sqrt()?.affine(1.0, EPSILON.into())?;
            let step = (m.affine(c1, 0.0)? / denom)?.affine(learning_rate.into(), 0.0)?;
            out.push((p - step)?);
            ms.push(m.detach());
            vs.push(v.detach());
        }
        self.m = self.m.with_params(ms);
        self.v = self.v.with_params(vs);
        Ok(out)
    }
}
