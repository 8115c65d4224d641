//! Linear-quadratic design: zero-order-hold discretisation, the discrete
//! algebraic Riccati equation, LQR and steady-state Kalman gains.
//!
//! The DARE
//!
//! ```text
//! P = A'PA - A'PB (R + B'PB)^-1 B'PA + Q
//! ```
//!
//! is solved by the structure-preserving doubling algorithm (Chu, Fan, Lin
//! & Wang 2004, "Structure-preserving algorithms for periodic discrete-time
//! algebraic Riccati equations", Int. J. Control 77:767-788; Anderson 1978
//! for the doubling idea): with A0 = A, G0 = B R^-1 B', H0 = Q,
//!
//! ```text
//! W  = I + G_k H_k
//! A_{k+1} = A_k W^-1 A_k
//! G_{k+1} = G_k + A_k W^-1 G_k A_k'
//! H_{k+1} = H_k + A_k' H_k W^-1 A_k
//! ```
//!
//! H_k converges quadratically to the stabilising P when (A, B) is
//! stabilisable and (A, Q^1/2) detectable: each step doubles the horizon
//! of the Riccati difference equation it sums.

use nalgebra::DMatrix;

/// Zero-order-hold discretisation of x' = A x + B u over `dt_s`:
/// exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]].
pub fn discretise(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut z = DMatrix::<f64>::zeros(n + m, n + m);
    z.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    z.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    let e = z.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// The stabilising solution of the DARE for (A, B, Q, R).
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, String> {
    let n = a.nrows();
    let r_inv = r
        .clone()
        .try_inverse()
        .ok_or("the control weight R is singular")?;
    let (mut ak, mut gk, mut hk) = (a.clone(), b * r_inv * b.transpose(), q.clone());
    let eye = DMatrix::<f64>::identity(n, n);
    for _ in 0..200 {
        let w_inv = (&eye + &gk * &hk)
            .try_inverse()
            .ok_or("the doubling iteration met a singular matrix")?;
        let a_next = &ak * &w_inv * &ak;
        let g_next = &gk + &ak * &w_inv * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w_inv * &ak;
        let change = (&h_next - &hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        (ak, gk, hk) = (a_next, g_next, h_next);
        if change < 1e-13 {
            // Symmetrise what rounding left.
            return Ok((&hk + hk.transpose()) * 0.5);
        }
    }
    Err("the Riccati equation did not converge (is the pair stabilisable?)".into())
}

/// The LQR state feedback u = -K x minimising sum x'Qx + u'Ru, and P.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), String> {
    let p = dare(a, b, q, r)?;
    let s = r + b.transpose() * &p * b;
    let k = s.try_inverse().ok_or("R + B'PB is singular")? * b.transpose() * &p * a;
    Ok((k, p))
}

/// The steady-state Kalman filter of x+ = A x + w, z = C x + v (cov Q, R):
/// the gain L of the measurement update x = x- + L (z - C x-), and the
/// a-priori covariance P (the DARE of the dual pair (A', C')).
pub fn kalman(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), String> {
    let p = dare(&a.transpose(), &c.transpose(), q, r)?;
    let s = c * &p * c.transpose() + r;
    let l = &p * c.transpose() * s.try_inverse().ok_or("C P C' + R is singular")?;
    Ok((l, p))
}

/// The largest modulus of the eigenvalues of `m`.
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Riccati difference equation iterated to convergence: a second,
    /// independent (linear-rate) method.
    fn dare_by_iteration(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let mut p = q.clone();
        for _ in 0..2_000_000 {
            let s = (r + b.transpose() * &p * b).try_inverse().unwrap();
            let next =
                a.transpose() * &p * a - a.transpose() * &p * b * s * b.transpose() * &p * a + q;
            if (&next - &p).norm() < 1e-12 * next.norm() {
                return next;
            }
            p = next;
        }
        panic!("no convergence");
    }

    #[test]
    fn scalar_dare_has_its_closed_form() {
        // p = a^2 p - a^2 p^2 b^2/(r + b^2 p) + q  <=>
        // b^2 p^2 + (r - a^2 r - q b^2) p - q r = 0, the positive root.
        let (a, b, q, r) = (1.2_f64, 0.5, 2.0, 3.0);
        let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
        let want = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let m = |x: f64| DMatrix::from_element(1, 1, x);
        let p = dare(&m(a), &m(b), &m(q), &m(r)).unwrap();
        assert!(
            (p[(0, 0)] - want).abs() < 1e-10 * want,
            "{} vs {want}",
            p[(0, 0)]
        );
    }

    #[test]
    fn doubling_agrees_with_the_difference_equation_and_stabilises() {
        // A ship-like system: a double integrator with a lagged input and
        // an unstable pole, discretised at 0.05 s.
        let ac = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.02, 1.0, 0.0, 0.0, -0.5]);
        let bc = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 0.5]);
        let (a, b) = discretise(&ac, &bc, 0.05);
        assert!(spectral_radius(&a) > 1.0, "open loop unstable");
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.1, 0.01]));
        let r = DMatrix::from_element(1, 1, 10.0);
        let p = dare(&a, &b, &q, &r).unwrap();
        let p2 = dare_by_iteration(&a, &b, &q, &r);
        assert!(
            (&p - &p2).norm() < 1e-7 * p2.norm(),
            "doubling {p} vs iteration {p2}"
        );
        let (k, _) = lqr(&a, &b, &q, &r).unwrap();
        let rho = spectral_radius(&(&a - &b * &k));
        assert!(rho < 1.0, "closed loop spectral radius {rho}");
    }

    #[test]
    fn zoh_matches_the_closed_form_of_a_first_order_lag() {
        // x' = -x/tau + u/tau: Ad = e^(-dt/tau), Bd = 1 - e^(-dt/tau).
        let tau = 4.0;
        let (a, b) = discretise(
            &DMatrix::from_element(1, 1, -1.0 / tau),
            &DMatrix::from_element(1, 1, 1.0 / tau),
            0.5,
        );
        let e = (-0.5f64 / tau).exp();
        assert!((a[(0, 0)] - e).abs() < 1e-14 && (b[(0, 0)] - (1.0 - e)).abs() < 1e-14);
    }

    #[test]
    fn kalman_gain_of_a_random_walk_has_its_closed_form() {
        // x+ = x + w (var q), z = x + v (var r): the a-priori variance is
        // p = (q + sqrt(q^2 + 4 q r))/2, the gain p/(p + r).
        let (q, r) = (0.3_f64, 2.0);
        let p = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
        let m = |x: f64| DMatrix::from_element(1, 1, x);
        let (l, pp) = kalman(&m(1.0), &m(1.0), &m(q), &m(r)).unwrap();
        assert!((pp[(0, 0)] - p).abs() < 1e-12);
        assert!((l[(0, 0)] - p / (p + r)).abs() < 1e-12);
    }
}
