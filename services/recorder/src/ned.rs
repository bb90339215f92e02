//! Frames and small geometry: NED as Rerun sees it, body attitude as a quaternion, colours.
//!
//! The world is logged in NED as the buses carry it — x = North, y = East, z = Down, metres —
//! and the `world` entity declares it with Rerun's `ViewCoordinates::FRD` (X = Forward,
//! Y = Right, Z = Down). That is the conversion: the viewer then knows that "up" is −z (towards
//! the surface) and that the frame is right-handed (N × E = D), while every hovered value
//! still reads as the N, E, D of `timeseries.csv`. The body frame is the thesis' (x forward,
//! y starboard, z down) and its attitude is the ZYX Euler rotation R(Θ) = R_z(ψ) R_y(θ) R_x(φ)
//! (thesis eq. 2.21–2.23), logged as the quaternion q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ).

/// The quaternion [x, y, z, w] of R(Θ) = R_z(ψ) R_y(θ) R_x(φ), body → NED (eq. 2.23).
pub fn quat_ned_from_body(roll_rad: f64, pitch_rad: f64, yaw_rad: f64) -> [f64; 4] {
    let (sr, cr) = (0.5 * roll_rad).sin_cos();
    let (sp, cp) = (0.5 * pitch_rad).sin_cos();
    let (sy, cy) = (0.5 * yaw_rad).sin_cos();
    // q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ), expanded.
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// Rotates `v` by the unit quaternion `q` = [x, y, z, w] (v' = q v q*).
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = q;
    // t = 2 (q_vec × v); v' = v + w t + q_vec × t
    let t = [
        2.0 * (y * v[2] - z * v[1]),
        2.0 * (z * v[0] - x * v[2]),
        2.0 * (x * v[1] - y * v[0]),
    ];
    [
        v[0] + w * t[0] + (y * t[2] - z * t[1]),
        v[1] + w * t[1] + (z * t[0] - x * t[2]),
        v[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}

/// R(Θ)ᵀ v: a NED vector in body axes.
pub fn ned_to_body(roll_rad: f64, pitch_rad: f64, yaw_rad: f64, v: [f64; 3]) -> [f64; 3] {
    let q = quat_ned_from_body(roll_rad, pitch_rad, yaw_rad);
    rotate([-q[0], -q[1], -q[2], q[3]], v)
}

/// Wraps an angle to (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let mut x =
        (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    if x <= -std::f64::consts::PI {
        x += 2.0 * std::f64::consts::PI;
    }
    x
}

/// NED → the f32 triple Rerun stores (identity on the axes; see the module doc).
pub fn view(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// Points of a horizontal circle of radius `r` around (N, E) at depth `d`, closed (first point
/// repeated), `n` segments.
pub fn circle_ned(center_ne: [f64; 2], depth_m: f64, r: f64, n: usize) -> Vec<[f64; 3]> {
    (0..=n)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            [
                center_ne[0] + r * a.cos(),
                center_ne[1] + r * a.sin(),
                depth_m,
            ]
        })
        .collect()
}

/// The viridis colour map at `x` ∈ [0, 1] (clamped), 8-bit sRGB: dark violet (thin ice) to
/// yellow (thick ice). Piecewise-linear through nine samples of matplotlib's table.
pub fn viridis(x: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 44.0, 122.0],
        [59.0, 81.0, 139.0],
        [44.0, 113.0, 142.0],
        [33.0, 144.0, 141.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = x * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let mut out = [0u8; 3];
    for (c, o) in out.iter_mut().enumerate() {
        *o = (STOPS[i][c] + f * (STOPS[i + 1][c] - STOPS[i][c])).round() as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-12;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < EPS)
    }

    /// The body x axis in NED is the first column of R(Θ) (eq. 2.23):
    /// [cψ cθ, sψ cθ, −sθ]; the body z axis is [cψ sθ cφ + sψ sφ, sψ sθ cφ − cψ sφ, cθ cφ].
    #[test]
    fn quaternion_matches_the_zyx_rotation_matrix() {
        for &(phi, theta, psi) in &[
            (0.0, 0.0, 0.0),
            (0.1, -0.2, 0.3),
            (-0.5, 0.4, 2.9),
            (0.3, 1.2, -1.7),
        ] {
            let q = quat_ned_from_body(phi, theta, psi);
            let n: f64 = q.iter().map(|x| x * x).sum();
            assert!((n - 1.0).abs() < EPS, "unit quaternion, |q|² = {n}");
            let (sf, cf) = f64::sin_cos(phi);
            let (st, ct) = f64::sin_cos(theta);
            let (sp, cp) = f64::sin_cos(psi);
            assert!(close(rotate(q, [1.0, 0.0, 0.0]), [cp * ct, sp * ct, -st]));
            assert!(close(
                rotate(q, [0.0, 0.0, 1.0]),
                [cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf]
            ));
            let v = [0.3, -1.1, 2.0];
            assert!(close(ned_to_body(phi, theta, psi, rotate(q, v)), v));
        }
    }

    /// Heading 90° points the nose East; positive pitch (nose up, eq. 2.21) makes the nose's
    /// D component negative, i.e. towards the surface.
    #[test]
    fn ned_conventions() {
        let east = rotate(
            quat_ned_from_body(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            [1.0, 0.0, 0.0],
        );
        assert!(close(east, [0.0, 1.0, 0.0]));
        let up = rotate(quat_ned_from_body(0.0, 0.3, 0.0), [1.0, 0.0, 0.0]);
        assert!(up[2] < 0.0);
        assert_eq!(view([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
    }

    #[test]
    fn wrap_and_circle() {
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
        let c = circle_ned([10.0, -5.0], 15.0, 10.0, 48);
        assert_eq!(c.len(), 49);
        for p in &c {
            let r = ((p[0] - 10.0).powi(2) + (p[1] + 5.0).powi(2)).sqrt();
            assert!((r - 10.0).abs() < 1e-9 && p[2] == 15.0);
        }
    }

    #[test]
    fn viridis_ends_and_monotone_green() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(f64::NAN), [68, 1, 84]);
        let mut last = 0;
        for i in 0..=100 {
            let g = viridis(i as f64 / 100.0)[1];
            assert!(g >= last, "viridis green channel rises");
            last = g;
        }
    }
}
