//! The compliant wrist and the force/torque sensor it implies (PEG_IN_HOLE.md §2.4). The wrist
//! is an explicit spring-damper from the commanded hand pose to the peg's grip point; at rest the
//! contact wrench is whatever balances the spring and gravity, so the sensor is a pure function of
//! the poses — no contact impulses, no solver velocities.
//!
//! Vectors are nalgebra's, through rapier's re-export (rapier's own `Vector` is glam's). Every
//! nalgebra operation used here is componentwise or `perp` (`a.x * b.y - a.y * b.x`), so each
//! expression rounds exactly as the scalar code it replaced: the physics digests do not move.

use rapier2d_f64::na;

/// A 2-D vector (m, N or m/s).
pub type Vector2 = na::Vector2<f64>;

/// A planar pose of the peg's tip (bottom centre): x, y, angle (0 = upright, ccw positive).
/// It keeps `libm::sin` and `libm::cos` of its angle: a physics step reads each pose's axis
/// three to five times (grip point, spring, damper lever, outline), and the same function of
/// the same angle is the same bits, so computing them once changes no digest (issue 11). The
/// angle is private so that nothing can change it without its sine and cosine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TipPose {
    pub x: f64,
    pub y: f64,
    angle: f64,
    sin: f64,
    cos: f64,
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

impl TipPose {
    /// The pose at (`x`, `y`) turned by `angle`.
    pub fn new(x: f64, y: f64, angle: f64) -> TipPose {
        TipPose { x, y, angle, sin: libm::sin(angle), cos: libm::cos(angle) }
    }

    /// The pose at [`Self::along`]`(length)`, turned the same: its sine and cosine carry over.
    pub fn moved_along(&self, length: f64) -> TipPose {
        let p = self.along(length);
        TipPose { x: p.x, y: p.y, ..*self }
    }

    /// The angle (0 = upright, ccw positive).
    pub fn angle(&self) -> f64 {
        self.angle
    }

    /// `libm::sin` and `libm::cos` of the angle.
    pub fn sine_cosine(&self) -> (f64, f64) {
        (self.sin, self.cos)
    }

    /// The tip's position.
    fn position(&self) -> Vector2 {
        Vector2::new(self.x, self.y)
    }

    /// The unit vector up the peg's axis, (−sin, cos): `along` adds `length` times it, which
    /// rounds as `x − length·sin`, `y + length·cos` (negation is exact).
    fn axis(&self) -> Vector2 {
        Vector2::new(-self.sin, self.cos)
    }

    /// The point `length` up the peg's axis from the tip.
    pub fn along(&self, length: f64) -> Vector2 {
        self.position() + length * self.axis()
    }
}

impl Wrist {
    /// Spring force on the peg at its grip point and spring torque, from poses alone.
    pub fn spring(&self, hand: &TipPose, peg: &TipPose) -> (Vector2, f64) {
        let (gh, gp) = (hand.along(self.length), peg.along(self.length));
        (self.k * (gh - gp), self.k_angle * (hand.angle - peg.angle))
    }

    /// Spring plus damper: the wrench applied every physics step. `hand_rate` is the hand's
    /// (dx, dy, dangle)/dt during a ramp; `grip_velocity` and `angular_velocity` are the peg's.
    pub fn wrench(
        &self,
        hand: &TipPose,
        hand_rate: [f64; 3],
        peg: &TipPose,
        grip_velocity: Vector2,
        angular_velocity: f64,
    ) -> (Vector2, f64) {
        let (spring, torque) = self.spring(hand, peg);
        let hand_grip_velocity = Vector2::new(hand_rate[0], hand_rate[1]) - self.turning(hand) * hand_rate[2];
        (spring + self.c * (hand_grip_velocity - grip_velocity), torque + self.c_angle * (hand_rate[2] - angular_velocity))
    }

    /// The hand's grip point moves with its tip and turns about it: its velocity is the tip's
    /// minus this times the turn rate. (length·cos, length·sin) is the grip lever turned a
    /// quarter clockwise; it is scaled by length before the rate because the physics rounds
    /// (length·cos)·rate — length·rate first moves the pinned walk digest.
    fn turning(&self, hand: &TipPose) -> Vector2 {
        self.length * Vector2::new(hand.cos, hand.sin)
    }

    /// The contact wrench the workpiece exerts on the peg at rest, about the tip:
    /// f = −(F_spring + m·g), τ = −(T_spring + (grip − tip) × F_spring + (com − tip) × m·g).
    /// Free space reads (0, 0, 0); fy > 0 when pushed up; τ > 0 when the support is right of the tip.
    pub fn contact_wrench(&self, hand: &TipPose, peg: &TipPose, weight: Vector2) -> [f64; 3] {
        let (spring, torque) = self.spring(hand, peg);
        let lever_grip = peg.along(self.length) - peg.position();
        let lever_com = peg.along(self.length / 2.0) - peg.position();
        let f = -(spring + weight);
        let tau = -(torque + lever_grip.perp(&spring) + lever_com.perp(&weight));
        [f.x, f.y, tau]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WRIST: Wrist = Wrist { k: 1000.0, c: 7.67, k_angle: 0.5, c_angle: 3.96e-3, length: 0.04 };

    #[test]
    fn a_freely_hanging_peg_reads_zero() {
        let m = 0.03 * 9.81;
        let hand = TipPose::new(0.0, 0.0, 0.0);
        let sag = m / WRIST.k;
        let peg = TipPose::new(0.0, -sag, 0.0);
        let f = WRIST.contact_wrench(&hand, &peg, Vector2::new(0.0, -m));
        assert!(f.iter().all(|v| v.abs() < 1e-12), "{f:?}");
    }

    #[test]
    fn pushing_down_on_a_support_reads_positive_fy() {
        let hand = TipPose::new(0.0, -0.002, 0.0);
        let peg = TipPose::new(0.0, 0.0, 0.0);
        let f = WRIST.contact_wrench(&hand, &peg, Vector2::new(0.0, -0.2943));
        assert!((f[1] - (2.0 + 0.2943)).abs() < 1e-9 && f[0].abs() < 1e-12 && f[2].abs() < 1e-12, "{f:?}");
    }
}
