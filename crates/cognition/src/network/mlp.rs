//! The multilayer perceptron: dense layers, ReLU between them, a linear output.

use candle_core::{DType, Device, Result, Tensor};
use rand::RngExt;
use rand::rngs::StdRng;

/// Parameters of a dense network with the layer sizes `sizes` (inputs first, outputs
/// last), stored as `[w0, b0, w1, b1, …]` with `w` of shape `[in, out]`. Updates
/// build new tensors rather than writing in place, so a clone is an independent copy.
#[derive(Debug, Clone)]
pub struct Mlp {
    sizes: Vec<usize>,
    params: Vec<Tensor>,
}

impl Mlp {
    /// Weights and biases uniform in ±1/√fan-in (PyTorch's default for a linear
    /// layer), drawn from `rng` layer by layer, weights row-major before biases.
    pub fn new(sizes: &[usize], rng: &mut StdRng) -> Result<Self> {
        let mut flat = Vec::with_capacity(param_count(sizes));
        for pair in sizes.windows(2) {
            let bound = 1.0 / (pair[0] as f32).sqrt();
            let n = pair[0] * pair[1] + pair[1];
            flat.extend((0..n).map(|_| rng.random_range(-bound..bound)));
        }
        Self::from_flat(sizes, &flat)
    }

    /// All parameters zero (the shape of Adam's moments).
    pub fn zeros(sizes: &[usize]) -> Result<Self> {
        Self::from_flat(sizes, &vec![0.0; param_count(sizes)])
    }

    /// Parameters from their flat layout (see [`Mlp::flat`]).
    pub fn from_flat(sizes: &[usize], flat: &[f32]) -> Result<Self> {
        if flat.len() != param_count(sizes) || sizes.len() < 2 {
            return Err(candle_core::Error::Msg(format!(
                "{} parameters do not fit layers {sizes:?}",
                flat.len()
            )));
        }
        let mut params = Vec::with_capacity(2 * (sizes.len() - 1));
        let mut at = 0;
        for pair in sizes.windows(2) {
            let (i, o) = (pair[0], pair[1]);
            params.push(Tensor::from_slice(
                &flat[at..at + i * o],
                (i, o),
                &Device::Cpu,
            )?);
            at += i * o;
            params.push(Tensor::from_slice(&flat[at..at + o], o, &Device::Cpu)?);
            at += o;
        }
        Ok(Self {
            sizes: sizes.to_vec(),
            params,
        })
    }

    /// Replaces the parameters with tensors of the same shapes.
    pub fn with_params(&self, params: Vec<Tensor>) -> Self {
        Self {
            sizes: self.sizes.clone(),
            params,
        }
    }

    /// Layer sizes, inputs first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The parameter tensors, `[w0, b0, w1, b1, …]`.
    pub fn params(&self) -> &[Tensor] {
        &self.params
    }

    /// Every parameter in order: each layer's weights row-major, then its biases.
    pub fn flat(&self) -> Result<Vec<f32>> {
        let mut out = Vec::with_capacity(param_count(&self.sizes));
        for p in &self.params {
            out.extend(p.flatten_all()?.to_vec1::<f32>()?);
        }
        Ok(out)
    }

    /// The outputs for a batch `x` of shape `[n, inputs]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        forward(&self.params, x)
    }

    /// Widens the output layer to `outputs` units; the new units' weights and
    /// biases are zero, so every old output is unchanged and every new one is 0.
    pub fn grow_outputs(&mut self, outputs: usize) -> Result<()> {
        let last = self.sizes.len() - 1;
        let old = self.sizes[last];
        if outputs <= old {
            return Ok(());
        }
        let k = self.params.len();
        let hidden = self.sizes[last - 1];
        let extra_w = Tensor::zeros((hidden, outputs - old), DType::F32, &Device::Cpu)?;
        let extra_b = Tensor::zeros(outputs - old, DType::F32, &Device::Cpu)?;
        self.params[k - 2] = Tensor::cat(&[&self.params[k - 2], &extra_w], 1)?;
        self.params[k - 1] = Tensor::cat(&[&self.params[k - 1], &extra_b], 0)?;
        self.sizes[last] = outputs;
        Ok(())
    }
}

/// The outputs of the network with parameters `params` for a batch `x`: ReLU after
/// every layer but the last.
pub fn forward(params: &[Tensor], x: &Tensor) -> Result<Tensor> {
    let layers = params.len() / 2;
    let mut h = x.clone();
    for (k, wb) in params.chunks_exact(2).enumerate() {
        h = h.matmul(&wb[0])?.broadcast_add(&wb[1])?;
        if k + 1 < layers {
            h = h.relu()?;
        }
    }
    Ok(h)
}

/// Parameters of a network with layer sizes `sizes`.
pub fn param_count(sizes: &[usize]) -> usize {
    sizes.windows(2).map(|p| p[0] * p[1] + p[1]).sum()
}
