//! Optimizers for the SRWNN weights: plain gradient descent (the paper's, eq. 26), heavy-ball
//! momentum and Adam, all with the per-group learning rates of eq. (27). Their state is
//! `Weights`-shaped, so they are `no_std`, heap-free and `Copy`-cheap to clone.

use nalgebra::RealField;

use super::{PerGroup, Srwnn, SrwnnError, Weights};

/// Something that turns a loss gradient `dJ/dW` into a weight update.
pub trait Optimizer<T: RealField + Copy, const NI: usize, const NW: usize>: Clone {
    /// Applies one update to `net` from the loss gradient `grad_loss = dJ/dW`. On an error
    /// the network is unchanged (the caller restores the optimizer if it needs to).
    fn step(
        &mut self,
        net: &mut Srwnn<T, NI, NW>,
        grad_loss: &Weights<T, NI, NW>,
    ) -> Result<(), SrwnnError>;

    /// Forgets accumulated state (moments, step count).
    fn reset(&mut self);
}

/// Plain gradient descent, `W_g -= eta_g dJ/dW_g` (eqs. 26–27).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sgd<T> {
    /// Learning rates per group.
    pub lr: PerGroup<T>,
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Optimizer<T, NI, NW> for Sgd<T> {
    fn step(
        &mut self,
        net: &mut Srwnn<T, NI, NW>,
        grad_loss: &Weights<T, NI, NW>,
    ) -> Result<(), SrwnnError> {
        self.lr.validate_rates()?;
        net.apply_update_grouped(grad_loss, &self.lr, -T::one())
    }

    fn reset(&mut self) {}
}

/// Heavy-ball momentum: `v = beta v + dJ/dW`, `W_g -= eta_g v_g`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Momentum<T, const NI: usize, const NW: usize> {
    /// Learning rates per group.
    pub lr: PerGroup<T>,
    /// Momentum factor in `[0, 1)`.
    pub beta: T,
    velocity: Weights<T, NI, NW>,
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Momentum<T, NI, NW> {
    /// A momentum optimizer; `beta` must be in `[0, 1)`.
    pub fn new(lr: PerGroup<T>, beta: T) -> Result<Self, SrwnnError> {
        lr.validate_rates()?;
        if !(beta >= T::zero() && beta < T::one()) {
            return Err(SrwnnError::InvalidConfig("beta"));
        }
        Ok(Self {
            lr,
            beta,
            velocity: Weights::zeros(),
        })
    }
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Optimizer<T, NI, NW>
    for Momentum<T, NI, NW>
{
    fn step(
        &mut self,
        net: &mut Srwnn<T, NI, NW>,
        grad_loss: &Weights<T, NI, NW>,
    ) -> Result<(), SrwnnError> {
        let mut v = self.velocity.map(|x| x * self.beta);
        v.axpy(T::one(), grad_loss);
        net.apply_update_grouped(&v, &self.lr, -T::one())?;
        self.velocity = v;
        Ok(())
    }

    fn reset(&mut self) {
        self.velocity = Weights::zeros();
    }
}

/// Adam (Kingma and Ba, 2015) with per-group step sizes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adam<T, const NI: usize, const NW: usize> {
    /// Step sizes per group.
    pub lr: PerGroup<T>,
    /// First-moment decay, in `[0, 1)` (usually 0.9).
    pub beta1: T,
    /// Second-moment decay, in `[0, 1)` (usually 0.999).
    pub beta2: T,
    /// Denominator offset, `> 0` (usually 1e-8).
    pub eps: T,
    m: Weights<T, NI, NW>,
    v: Weights<T, NI, NW>,
    b1t: T,
    b2t: T,
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Adam<T, NI, NW> {
    /// Adam with `beta1 = 0.9`, `beta2 = 0.999`, `eps = 1e-8`.
    pub fn new(lr: PerGroup<T>) -> Result<Self, SrwnnError> {
        Self::with_params(
            lr,
            nalgebra::convert(0.9),
            nalgebra::convert(0.999),
            nalgebra::convert(1e-8),
        )
    }

    /// Adam with explicit hyper-parameters.
    pub fn with_params(lr: PerGroup<T>, beta1: T, beta2: T, eps: T) -> Result<Self, SrwnnError> {
        lr.validate_rates()?;
        if !(beta1 >= T::zero() && beta1 < T::one()) {
            return Err(SrwnnError::InvalidConfig("beta1"));
        }
        if !(beta2 >= T::zero() && beta2 < T::one()) {
            return Err(SrwnnError::InvalidConfig("beta2"));
        }
        if !super::is_positive(eps) || !eps.is_finite() {
            return Err(SrwnnError::InvalidConfig("eps"));
        }
        Ok(Self {
            lr,
            beta1,
            beta2,
            eps,
            m: Weights::zeros(),
            v: Weights::zeros(),
            b1t: T::one(),
            b2t: T::one(),
        })
    }
}

impl<T: RealField + Copy, const NI: usize, const NW: usize> Optimizer<T, NI, NW>
    for Adam<T, NI, NW>
{
    fn step(
        &mut self,
        net: &mut Srwnn<T, NI, NW>,
        grad_loss: &Weights<T, NI, NW>,
    ) -> Result<(), SrwnnError> {
        let one = T::one();
        let (b1, b2) = (self.beta1, self.beta2);
        let mut m = self.m;
        let mut v = self.v;
        for ((mi, vi), g) in m.iter_mut().zip(v.iter_mut()).zip(grad_loss.iter()) {
            *mi = b1 * *mi + (one - b1) * g;
            *vi = b2 * *vi + (one - b2) * g * g;
        }
        let b1t = self.b1t * b1;
        let b2t = self.b2t * b2;
        let c1 = one / (one - b1t);
        let c2 = one / (one - b2t);
        let mut dir = Weights::zeros();
        for ((di, mi), vi) in dir.iter_mut().zip(m.iter()).zip(v.iter()) {
            *di = (mi * c1) / ((vi * c2).sqrt() + self.eps);
        }
        net.apply_update_grouped(&dir, &self.lr, -one)?;
        self.m = m;
        self.v = v;
        self.b1t = b1t;
        self.b2t = b2t;
        Ok(())
    }

    fn reset(&mut self) {
        self.m = Weights::zeros();
        self.v = Weights::zeros();
        self.b1t = T::one();
        self.b2t = T::one();
    }
}
