//! The rover's input behind a `Twist`: the filter works on accelerations,
//! the base takes speeds.

use crate::msgs::Twist;

/// The map between a velocity command and the rover model's input
/// `u = (a, omega)` over one control period `T`:
///
/// ```text
/// reference:  a_ref = sat_a((clamp(v_nav, v_max) - v_c) / T),  omega_ref = sat_omega(omega_nav)
/// command:    v_cmd = v_c + a T,                               omega_cmd = omega
/// ```
///
/// with `v_c` the speed the previous command ramped the base to. A base
/// that ramps its speed linearly to each new setpoint over one period (after
/// the command delay) then moves exactly as the model `vdot = a` under a
/// zero-order hold of `a`: the filter's sampled-data guarantee applies. The
/// planner's speed is reached in one period when the acceleration limit
/// allows, else at `a_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistMapping {
    /// The control period `T` \[s\].
    pub period: f64,
    /// `a_m` \[m/s²\].
    pub a_m: f64,
    /// `omega_m` \[rad/s\].
    pub omega_m: f64,
    /// The base's top speed \[m/s\].
    pub v_max: f64,
}

impl TwistMapping {
    /// The reference input `(a_ref, omega_ref)` for the planner's command
    /// `nav` when the base's speed is `v_c`.
    pub fn reference(&self, nav: &Twist, v_c: f64) -> [f64; 2] {
        let v_ref = nav.linear[0].clamp(-self.v_max, self.v_max);
        [
            ((v_ref - v_c) / self.period).clamp(-self.a_m, self.a_m),
            nav.angular[2].clamp(-self.omega_m, self.omega_m),
        ]
    }

    /// The velocity command for the filtered input `u` from the speed `v_c`,
    /// and whether the speed had to be clamped to `v_max` (outside the
    /// model: reported in the status).
    pub fn command(&self, v_c: f64, u: [f64; 2]) -> (Twist, bool) {
        let v = v_c + u[0] * self.period;
        let clamped = v.clamp(-self.v_max, self.v_max);
        (Twist::planar(clamped, u[1]), clamped != v)
    }
}
