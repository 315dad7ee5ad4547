//! The 3D turtle (ABOP §1.5, §2.2): a module string into branches and leaves.
//!
//! The turtle's state is a position and a right-handed frame: heading H, left
//! L and up U with H x L = U. It starts at the origin on the ground with
//! H = +z (the trunk grows up), L = -x and U = -y: seen from the south
//! (looking north), `+` turns to the viewer's left.
//!
//! | module  | meaning (angle a [deg] defaults to the grammar's `angle`) |
//! |---------|-----------------------------------------------------------|
//! | `F(l)`  | draw a branch segment of length l [m] (default `step`)    |
//! | `f(l)`  | move by l [m] without drawing                              |
//! | `+(a)` `-(a)` | turn left / right: rotate about U by +a / -a         |
//! | `&(a)` `^(a)` | pitch down / up: rotate about L by +a / -a           |
//! | `\(a)` `/(a)` | roll left / right: rotate about H by +a / -a         |
//! | `\|`    | turn around: rotate about U by 180 deg                     |
//! | `$`     | roll about H until L is horizontal (ABOP §1.5)             |
//! | `[` `]` | push / pop the turtle's state (start / end a branch)        |
//! | `!(r)`  | set the radius to r [m]; `!` multiplies it by `radius_ratio` |
//! | `L(l, w)` | a leaf: a rhombus of length l along H and width w along L, normal U (none if l or w is 0) |
//!
//! Rotations are right-handed about the named axis, so `+` moves H towards L,
//! `&` moves H towards -U and `\` moves L towards U. Other letters draw
//! nothing.
//!
//! Tropism (ABOP §2.2, eq. 2.4): after each `F` the frame turns about H x T by
//! the angle e |H x T|, bending the heading towards the tropism direction T
//! (unit) with elasticity e.
//!
//! Each `F` is one branch record. Its base radius is the turtle's radius when
//! drawn; its top radius is the radius at the next `F` of the same axis (or at
//! the `]` or end that closes the axis), so `!` between segments tapers the
//! cones into a continuous pipe.

use super::derive::ModuleString;
use super::grammar::{turtle_arguments, TurtleSettings};
use super::{leaf_from_polygon, Branch, Plant, MAX_BRANCH_EXTENT};
use crate::error::{Error, Result};
use crate::geometry::{DMat3, DMat4, DVec3};
use glam::DVec4;

#[derive(Debug, Clone, Copy)]
struct State {
    pos: DVec3,
    h: DVec3,
    l: DVec3,
    u: DVec3,
    radius: f64,
    /// The segment leaves attach to (the last drawn, inherited by branches).
    last: Option<usize>,
    /// The segment whose top radius the next `F` of this axis sets.
    open: Option<usize>,
}

impl State {
    fn rotate(&mut self, axis: DVec3, angle: f64) {
        let r = DMat3::from_axis_angle(axis, angle);
        self.h = (r * self.h).normalize();
        self.l = (r * self.l).normalize();
        // Keep the frame exactly right-handed and orthonormal.
        self.u = self.h.cross(self.l).normalize();
        self.l = self.u.cross(self.h);
    }
}

/// Interprets `string` with `settings`; branches and leaves in string order.
pub fn interpret(string: &ModuleString, settings: &TurtleSettings) -> Result<Plant> {
    let default = settings.angle_deg.to_radians();
    let tropism = DVec3::from_array(settings.tropism).normalize_or_zero();
    let e = settings.elasticity;
    let mut branches: Vec<Branch> = Vec::new();
    let mut leaves = Vec::new();
    let mut leaf_vertices = Vec::new();
    let mut stack: Vec<State> = Vec::new();
    let mut s = State {
        pos: DVec3::ZERO,
        h: DVec3::Z,
        l: -DVec3::X,
        u: -DVec3::Y,
        radius: settings.radius,
        last: None,
        open: None,
    };
    for i in 0..string.len() {
        let p = string.params_of(i);
        // The parser refuses what no production takes; a production may
        // still leave a turtle symbol more arguments than it reads.
        if let Some(most) = turtle_arguments(string.symbols[i]).filter(|&m| p.len() > m) {
            return Err(Error::parameter(
                "grammar",
                format!(
                    "module {i}: '{}' has {} arguments after the derivation, but the turtle \
                     reads at most {most}",
                    string.symbols[i] as char,
                    p.len()
                ),
            ));
        }
        let angle = || p.first().map_or(default, |a| a.to_radians());
        match string.symbols[i] {
            b'F' => {
                let len = p.first().copied().unwrap_or(settings.step);
                if len <= 0.0 {
                    continue;
                }
                // The limit given branches have (`Plant::from_parts`): past
                // it the prisms that occlude lose their precision.
                let size = len.max(s.radius).max(s.pos.length());
                if size > MAX_BRANCH_EXTENT {
                    return Err(Error::parameter(
                        "grammar",
                        format!(
                            "module {i}: a branch of length {len} m and radius {} m from \
                             ({}, {}, {}) reaches past {MAX_BRANCH_EXTENT:e} m (are the \
                             lengths in metres?)",
                            s.radius, s.pos.x, s.pos.y, s.pos.z
                        ),
                    ));
                }
                if let Some(o) = s.open {
                    branches[o].top_radius = s.radius;
                }
                let id = branches.len();
                branches.push(Branch {
                    id,
                    parent: s.last,
                    length: len,
                    base_radius: s.radius,
                    top_radius: s.radius,
                    transform: DMat4::from_cols(
                        s.l.extend(0.0),
                        s.u.extend(0.0),
                        s.h.extend(0.0),
                        DVec4::new(s.pos.x, s.pos.y, s.pos.z, 1.0),
                    ),
                    bears_leaves: false,
                    tree: 0,
                });
                s.pos += s.h * len;
                s.last = Some(id);
                s.open = Some(id);
                // Tropism: turn about H x T by e |H x T| (ABOP eq. 2.4).
                if e != 0.0 {
                    let axis = s.h.cross(tropism);
                    let m = axis.length();
                    if m > 1e-12 {
                        s.rotate(axis / m, e * m);
                    }
                }
            }
            b'f' => s.pos += s.h * p.first().copied().unwrap_or(settings.step),
            b'+' => s.rotate(s.u, angle()),
            b'-' => s.rotate(s.u, -angle()),
            b'&' => s.rotate(s.l, angle()),
            b'^' => s.rotate(s.l, -angle()),
            b'\\' => s.rotate(s.h, angle()),
            b'/' => s.rotate(s.h, -angle()),
            b'|' => s.rotate(s.u, std::f64::consts::PI),
            b'$' => {
                // L = (V x H) / |V x H| with V the vertical (ABOP §1.5).
                let l = DVec3::Z.cross(s.h);
                if l.length() > 1e-12 {
                    s.l = l.normalize();
                    s.u = s.h.cross(s.l);
                }
            }
            b'[' => {
                stack.push(s);
                s.open = None;
            }
            b']' => {
                if let Some(o) = s.open {
                    branches[o].top_radius = s.radius;
                }
                s = stack.pop().ok_or_else(|| {
                    Error::parameter("grammar", format!("module {i}: ']' without a matching '['"))
                })?;
            }
            b'!' => {
                s.radius = match p.first() {
                    Some(&r) => r,
                    None => s.radius * settings.radius_ratio,
                };
                if s.radius < 0.0 {
                    return Err(Error::parameter(
                        "grammar",
                        format!("module {i}: a radius must be >= 0 m, got {}", s.radius),
                    ));
                }
            }
            b'L' => {
                let len = p.first().copied().unwrap_or(settings.leaf_length);
                let w = p.get(1).copied().unwrap_or(settings.leaf_width);
                // A negative width would mirror the leaf (its normal -U), a
                // negative length turn it back over the branch.
                if len < 0.0 || w < 0.0 {
                    return Err(Error::parameter(
                        "grammar",
                        format!(
                            "module {i}: a leaf's length and width must be >= 0 m, got \
                             L({len}, {w})"
                        ),
                    ));
                }
                // A leaf of no size (one still to grow) draws nothing, as F(0).
                if len == 0.0 || w == 0.0 {
                    continue;
                }
                // A rhombus in the H-L plane, counter-clockwise seen from +U.
                let quad = [
                    s.pos,
                    s.pos + s.h * (0.5 * len) - s.l * (0.5 * w),
                    s.pos + s.h * len,
                    s.pos + s.h * (0.5 * len) + s.l * (0.5 * w),
                ];
                let index = leaves.len();
                let leaf = leaf_from_polygon(index, &quad, s.last).map_err(|err| match err {
                    Error::Geometry { message, .. } => Error::parameter(
                        "grammar",
                        format!("module {i} (leaf {index}, L({len}, {w})) {message}"),
                    ),
                    other => other,
                })?;
                leaves.push(leaf);
                leaf_vertices.extend(quad);
            }
            _ => {}
        }
    }
    if let Some(o) = s.open {
        branches[o].top_radius = s.radius;
    }
    // A top radius is set after its segment is drawn (by the next `!`).
    if let Some(b) = branches.iter().find(|b| b.top_radius > MAX_BRANCH_EXTENT) {
        return Err(Error::parameter(
            "grammar",
            format!(
                "branch {}: its top radius {} m passes {MAX_BRANCH_EXTENT:e} m (are the \
                 radii in metres?)",
                b.id, b.top_radius
            ),
        ));
    }
    let mut plant = Plant {
        branches,
        leaves,
        vertices_per_leaf: 4,
        leaf_vertices,
        tree_count: 0,
    };
    plant.cluster_by_branch();
    Ok(plant)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::derive::derive;
    use crate::plant::Grammar;

    fn plant(text: &str) -> Plant {
        let g = Grammar::parse(text).unwrap();
        interpret(&derive(&g, 1, None, None).unwrap(), &g.turtle).unwrap()
    }

    fn tip(b: &Branch) -> DVec3 {
        b.transform.transform_point3(DVec3::new(0.0, 0.0, b.length))
    }

    fn close(a: DVec3, b: DVec3) -> bool {
        (a - b).length() < 1e-12
    }

    #[test]
    fn f_plus_f_turns_left_seen_from_the_south() {
        // F up to (0,0,1); + turns H = +z towards L = -x by 90 deg; F to (-1,0,1).
        let p = plant("axiom: F + F\n");
        assert_eq!(p.branches.len(), 2);
        assert!(close(tip(&p.branches[0]), DVec3::new(0.0, 0.0, 1.0)));
        assert!(close(tip(&p.branches[1]), DVec3::new(-1.0, 0.0, 1.0)));
        assert_eq!(p.branches[1].parent, Some(0));
    }

    #[test]
    fn pitch_roll_and_brackets_by_hand() {
        // & pitches H = +z towards -U = +y; then F(2) ends at (0, 2, 1).
        let p = plant("angle: 90\naxiom: F & F(2)\n");
        assert!(close(tip(&p.branches[1]), DVec3::new(0.0, 2.0, 1.0)));
        // \ rolls (L = -x towards U = -y): then + turns H towards L = -y.
        let p = plant("axiom: F \\ + F\n");
        assert!(close(tip(&p.branches[1]), DVec3::new(0.0, -1.0, 1.0)));
        // A 60 deg branch then back on the main axis.
        let p = plant("angle: 60\naxiom: F [ - F ] F\n");
        let s = 3f64.sqrt() / 2.0;
        assert!(close(tip(&p.branches[1]), DVec3::new(s, 0.0, 1.5)));
        assert!(close(tip(&p.branches[2]), DVec3::new(0.0, 0.0, 2.0)));
        assert_eq!(p.branches[2].parent, Some(0));
        // | turns around.
        let p = plant("axiom: F(2) | F\n");
        assert!(close(tip(&p.branches[1]), DVec3::new(0.0, 0.0, 1.0)));
    }

    #[test]
    fn f_moves_without_drawing_slash_rolls_right_and_dollar_levels() {
        // f(2) moves the turtle up 2 m and draws nothing: one branch from (0,0,2).
        let p = plant("axiom: f(2) F\n");
        assert_eq!(p.branches.len(), 1);
        assert!(close(
            p.branches[0].transform.w_axis.truncate(),
            DVec3::new(0.0, 0.0, 2.0)
        ));
        assert!(close(tip(&p.branches[0]), DVec3::new(0.0, 0.0, 3.0)));
        // / rolls right: L = -x turns about H = +z by -90 deg to +y; + then turns H to +y.
        let p = plant("angle: 90\naxiom: F / + F\n");
        assert!(close(tip(&p.branches[1]), DVec3::new(0.0, 1.0, 1.0)));
        // After & the heading is +y with L = -x; \(30) tilts L out of the horizontal
        // and $ levels it again (L = z x H = -x), so + turns H to -x.
        let p = plant("angle: 90\naxiom: & \\(30) $ + F\n");
        assert!(close(tip(&p.branches[0]), DVec3::new(-1.0, 0.0, 0.0)));
        // Without $ the heading goes to L = (-cos 30, 0, sin 30).
        let p = plant("angle: 90\naxiom: & \\(30) + F\n");
        let c = 30f64.to_radians();
        assert!(close(
            tip(&p.branches[0]),
            DVec3::new(-c.cos(), 0.0, c.sin())
        ));
    }

    #[test]
    fn transforms_are_rigid_and_radii_taper() {
        let p = plant("angle: 33\naxiom: !(0.2) F & / F !(0.1) F ! F\nradius_ratio: 0.5\n");
        for b in &p.branches {
            let m = b.transform;
            let r = DMat3::from_cols(
                m.x_axis.truncate(),
                m.y_axis.truncate(),
                m.z_axis.truncate(),
            );
            assert!((r.transpose() * r - DMat3::IDENTITY).abs_diff_eq(DMat3::ZERO, 1e-12));
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
        let radii: Vec<(f64, f64)> = p
            .branches
            .iter()
            .map(|b| (b.base_radius, b.top_radius))
            .collect();
        assert_eq!(
            radii,
            vec![(0.2, 0.2), (0.2, 0.1), (0.1, 0.05), (0.05, 0.05)]
        );
    }

    #[test]
    fn leaves_face_up_after_pitching_and_have_the_rhombus_area() {
        // Pitch down 90 deg: H = +y, U = H x L = +z, so the leaf faces the sky.
        let p = plant("axiom: F [ & L(0.4, 0.2) ]\n");
        assert_eq!(p.leaves.len(), 1);
        let leaf = &p.leaves[0];
        assert!((leaf.area - 0.04).abs() < 1e-12);
        assert!(close(leaf.normal, DVec3::Z));
        assert!(close(leaf.center, DVec3::new(0.0, 0.2, 1.0)));
        assert_eq!(leaf.branch, Some(0));
        assert!(p.branches[0].bears_leaves);
    }

    fn error(text: &str) -> String {
        let g = Grammar::parse(text).unwrap();
        interpret(&derive(&g, 1, None, None).unwrap(), &g.turtle)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_leaf_of_no_length_or_width_draws_nothing() {
        // As F(0) draws no segment: a leaf still to grow (L(0.1 * t) at t = 0).
        // (Written as the constant 0, with no production for L, the parser
        // refuses it: it could never grow.)
        let p = plant(
            "depth: 1\naxiom: F A(0) [ & L(0.4, 0.2) ]\nA(t) -> L(t, 0.05) L(0.1, t) L(t, t)\n",
        );
        assert_eq!(p.leaves.len(), 1);
        assert!((p.leaves[0].area - 0.04).abs() < 1e-12);
        assert_eq!(p.leaf_vertices.len(), 4);
    }

    #[test]
    fn leaves_of_negative_size_are_refused() {
        // L(0.4, -0.2) would be the mirror image of L(0.4, 0.2), facing -U.
        let e = error("axiom: F [ & L(0.4, -0.2) ]\n");
        assert!(e.contains("module 3") && e.contains("L(0.4, -0.2)"), "{e}");
        let e = error("axiom: F L(-0.1, 0.05)\n");
        assert!(e.contains("must be >= 0 m"), "{e}");
    }

    #[test]
    fn branches_past_a_thousand_kilometres_are_refused() {
        for text in ["axiom: F(2e6)\n", "axiom: !(1e7) F\n", "axiom: f(3e6) F\n"] {
            let e = error(text);
            assert!(
                e.contains("module") && e.contains("past 1e6 m"),
                "{text}: {e}"
            );
        }
        // A top radius set by the `!` after the segment.
        let e = error("axiom: F [ F !(2e6) ] F\n");
        assert!(e.contains("branch 1: its top radius 2000000 m"), "{e}");
        // At the limit itself a branch is drawn.
        assert_eq!(plant("axiom: F(1e6)\n").branches.len(), 1);
    }

    #[test]
    fn tropism_bends_a_horizontal_branch_down() {
        // A horizontal F then a second: with e = 0.2 the heading turns by 0.2 rad towards -z.
        let p = plant("tropism: 0, 0, -1, 0.2\naxiom: & F F\n");
        let a = p.branches[1].transform.z_axis.truncate();
        assert!((a.z - (-(0.2f64).sin())).abs() < 1e-12, "{a}");
        // Straight up or down nothing bends.
        let p = plant("tropism: 0, 0, -1, 0.5\naxiom: F F\n");
        assert!(close(p.branches[1].transform.z_axis.truncate(), DVec3::Z));
    }
}
