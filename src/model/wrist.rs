//! The compliant wrist and the force/torque sensor it implies (PEG_IN_HOLE.md §2.4). The wrist
//! is an explicit spring-damper from the commanded hand pose to the peg's grip point; at rest the
//! contact wrench is whatever balances the spring and gravity, so the sensor is a pure function of
//! the poses — no contact impulses, no solver velocities.

/// A planar pose of the peg's tip (bottom centre): x, y, angle (0 = upright, ccw positive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipPose {
    pub x: f64,
    pub y: f64,
    pub angle: f64,
}

/// Spring and damper constants.
#[derive(Clone, Copy, Debug)]
pub struct Wrist {
    pub k: f64,
    pub c: f64,
    pub k_angle: f64,
    pub c_angle: f64,
    /// Tip to grip point.
    pub length: f64,
}

/// 2-D cross product a × b.
pub fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

impl TipPose {
    /// The point `length` up the peg's axis from the tip.
    pub fn along(&self, length: f64) -> [f64; 2] {
        [self.x - length * self.angle.sin(), self.y + length * self.angle.cos()]
    }
}

impl Wrist {
    /// Spring force on the peg at its grip point and spring torque, from poses alone.
    pub fn spring(&self, hand: &TipPose, peg: &TipPose) -> ([f64; 2], f64) {
        let (gh, gp) = (hand.along(self.length), peg.along(self.length));
        ([self.k * (gh[0] - gp[0]), self.k * (gh[1] - gp[1])], self.k_angle * (hand.angle - peg.angle))
    }

    /// Spring plus damper: the wrench applied every physics step. `hand_rate` is the hand's
    /// (dx, dy, dangle)/dt during a ramp; `grip_velocity` and `angular_velocity` are the peg's.
    pub fn wrench(
        &self,
        hand: &TipPose,
        hand_rate: [f64; 3],
        peg: &TipPose,
        grip_velocity: [f64; 2],
        angular_velocity: f64,
    ) -> ([f64; 2], f64) {
        let (spring, torque) = self.spring(hand, peg);
        // The hand's grip point moves with its tip and turns about it.
        let (s, c) = (hand.angle.sin(), hand.angle.cos());
        let hand_grip_velocity = [hand_rate[0] - self.length * c * hand_rate[2], hand_rate[1] - self.length * s * hand_rate[2]];
        (
            [
                spring[0] + self.c * (hand_grip_velocity[0] - grip_velocity[0]),
                spring[1] + self.c * (hand_grip_velocity[1] - grip_velocity[1]),
            ],
            torque + self.c_angle * (hand_rate[2] - angular_velocity),
        )
    }

    /// The contact wrench the workpiece exerts on the peg at rest, about the tip:
    /// f = −(F_spring + m·g), τ = −(T_spring + (grip − tip) × F_spring + (com − tip) × m·g).
    /// Free space reads (0, 0, 0); fy > 0 when pushed up; τ > 0 when the support is right of the tip.
    pub fn contact_wrench(&self, hand: &TipPose, peg: &TipPose, weight: [f64; 2]) -> [f64; 3] {
        let (spring, torque) = self.spring(hand, peg);
        let grip = peg.along(self.length);
        let com = peg.along(self.length / 2.0);
        let lever_grip = [grip[0] - peg.x, grip[1] - peg.y];
        let lever_com = [com[0] - peg.x, com[1] - peg.y];
        let fx = -(spring[0] + weight[0]);
        let fy = -(spring[1] + weight[1]);
        let tau = -(torque + cross(lever_grip, spring) + cross(lever_com, weight));
        [fx, fy, tau]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WRIST: Wrist = Wrist { k: 1000.0, c: 7.67, k_angle: 0.5, c_angle: 3.96e-3, length: 0.04 };

    #[test]
    fn a_freely_hanging_peg_reads_zero() {
        let m = 0.03 * 9.81;
        let hand = TipPose { x: 0.0, y: 0.0, angle: 0.0 };
        let sag = m / WRIST.k;
        let peg = TipPose { x: 0.0, y: -sag, angle: 0.0 };
        let f = WRIST.contact_wrench(&hand, &peg, [0.0, -m]);
        assert!(f.iter().all(|v| v.abs() < 1e-12), "{f:?}");
    }

    #[test]
    fn pushing_down_on_a_support_reads_positive_fy() {
        let hand = TipPose { x: 0.0, y: -0.002, angle: 0.0 };
        let peg = TipPose { x: 0.0, y: 0.0, angle: 0.0 };
        let f = WRIST.contact_wrench(&hand, &peg, [0.0, -0.2943]);
        assert!((f[1] - (2.0 + 0.2943)).abs() < 1e-9 && f[0].abs() < 1e-12 && f[2].abs() < 1e-12, "{f:?}");
    }
}
