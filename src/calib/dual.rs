//! Forward-mode automatic differentiation: a value with its gradient over `N` parameters.
//!
//! Used for the gyroscope fit's Jacobian, where the residual is a long chain of
//! quaternion products: `Dual` carries `∂/∂θ_j` of every intermediate exactly (no step
//! size, no truncation error), and the same generic code computes the plain residual
//! with `f64`.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the integrator needs, for `f64` and [`Dual`].
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// A constant.
    fn c(v: f64) -> Self;
    /// Multiply by a constant.
    fn scale(self, k: f64) -> Self;
    /// The value without derivatives.
    fn value(self) -> f64;
    /// 1 / √self.
    fn inv_sqrt(self) -> Self;
}

impl Real for f64 {
    fn c(v: f64) -> Self {
        v
    }
    fn scale(self, k: f64) -> Self {
        self * k
    }
    fn value(self) -> f64 {
        self
    }
    fn inv_sqrt(self) -> Self {
        1.0 / self.sqrt()
    }
}

/// A value and its gradient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const N: usize> {
    pub v: f64,
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The `i`-th independent variable with value `v`.
    pub fn var(v: f64, i: usize) -> Self {
        let mut d = [0.0; N];
        if let Some(x) = d.get_mut(i) {
            *x = 1.0;
        }
        Self { v, d }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self { v: self.v + o.v, d: std::array::from_fn(|i| self.d[i] + o.d[i]) }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self { v: self.v - o.v, d: std::array::from_fn(|i| self.d[i] - o.d[i]) }
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self { v: self.v * o.v, d: std::array::from_fn(|i| self.d[i] * o.v + self.v * o.d[i]) }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let v = self.v * inv;
        Self { v, d: std::array::from_fn(|i| (self.d[i] - v * o.d[i]) * inv) }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self { v: -self.v, d: self.d.map(|x| -x) }
    }
}

impl<const N: usize> Real for Dual<N> {
    fn c(v: f64) -> Self {
        Self { v, d: [0.0; N] }
    }
    #[inline]
    fn scale(self, k: f64) -> Self {
        Self { v: self.v * k, d: self.d.map(|x| x * k) }
    }
    fn value(self) -> f64 {
        self.v
    }
    #[inline]
    fn inv_sqrt(self) -> Self {
        let r = 1.0 / self.v.sqrt();
        let k = -0.5 * r / self.v;
        Self { v: r, d: self.d.map(|x| x * k) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_of_a_rational_expression() {
        // f(x, y) = x·y / (x + y) − 1/√x at (2, 3).
        let x = Dual::<2>::var(2.0, 0);
        let y = Dual::<2>::var(3.0, 1);
        let f = x * y / (x + y) - x.inv_sqrt();
        let (xv, yv) = (2.0f64, 3.0f64);
        assert!((f.v - (6.0 / 5.0 - 1.0 / xv.sqrt())).abs() < 1e-15);
        let dfx = yv * yv / (xv + yv).powi(2) + 0.5 * xv.powf(-1.5);
        let dfy = xv * xv / (xv + yv).powi(2);
        assert!((f.d[0] - dfx).abs() < 1e-15 && (f.d[1] - dfy).abs() < 1e-15, "{:?}", f.d);
        assert_eq!((-f).v, -f.v);
        assert_eq!(f.scale(2.0).d[1], 2.0 * f.d[1]);
    }
}
