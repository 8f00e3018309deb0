//! Turning a command's tokens into checked values: numbers, and orientations.

use super::Msg;
use crate::math::{Quat, Vec3};

/// The first `n` tokens of `args` as finite numbers, `names` naming them in messages.
/// Exactly `n` tokens are required, except for `camera` and `mesh`, whose further tokens
/// are an orientation the caller reads.
pub(super) fn numbers(cmd: &str, args: &[&str], names: &[&str], n: usize) -> Result<Vec<f32>, Msg> {
    let takes_orientation = matches!(cmd, "camera" | "mesh");
    if args.len() < n || (!takes_orientation && args.len() > n) {
        let extra = if takes_orientation {
            " [orientation]"
        } else {
            ""
        };
        return Err(format!(
            "'{cmd}' takes {n} numbers: {}{extra} (got {})",
            names.join(" "),
            args.len()
        ));
    }
    args[..n]
        .iter()
        .zip(names)
        .map(|(tok, what)| number(tok, &format!("{cmd} {what}")))
        .collect()
}

/// One finite number.
pub(super) fn number(tok: &str, what: &str) -> Result<f32, Msg> {
    let x: f32 = tok
        .parse()
        .map_err(|_| format!("'{tok}' is not a number (expected {what})"))?;
    if !x.is_finite() {
        return Err(format!(
            "'{tok}' is not finite (expected a finite number for {what})"
        ));
    }
    Ok(x)
}

pub(super) fn positive(what: &str, x: f32) -> Result<(), Msg> {
    if x > 0.0 {
        Ok(())
    } else {
        Err(format!("{what} {x} is not positive (expected a value > 0)"))
    }
}

pub(super) fn non_negative(what: &str, v: Vec3) -> Result<(), Msg> {
    if v.cmpge(Vec3::ZERO).all() {
        Ok(())
    } else {
        Err(format!(
            "{what} ({} {} {}) has a negative component (expected values >= 0)",
            v.x, v.y, v.z
        ))
    }
}

/// Parses an orientation sequence (possibly empty, giving the identity).
pub(super) fn orientation(tokens: &[&str]) -> Result<Quat, Msg> {
    let mut q = Quat::IDENTITY;
    let mut rest = tokens;
    while let Some((&kind, after)) = rest.split_first() {
        let (n, names): (usize, &[&str]) = match kind {
            "x" | "y" | "z" => (1, &["DEG"]),
            "q" => (4, &["W", "X", "Y", "Z"]),
            "a" => (4, &["DEG", "AX", "AY", "AZ"]),
            _ => {
                return Err(format!(
                    "unknown rotation '{kind}' (expected x DEG, y DEG, z DEG, q W X Y Z or a DEG AX AY AZ)"
                ));
            }
        };
        if after.len() < n {
            return Err(format!(
                "rotation '{kind}' takes {n} number{}: {} (got {})",
                if n == 1 { "" } else { "s" },
                names.join(" "),
                after.len()
            ));
        }
        let v: Vec<f32> = after[..n]
            .iter()
            .zip(names)
            .map(|(t, w)| number(t, &format!("rotation {kind} {w}")))
            .collect::<Result<_, _>>()?;
        let next = match kind {
            "x" => Quat::from_rotation_x(v[0].to_radians()),
            "y" => Quat::from_rotation_y(v[0].to_radians()),
            "z" => Quat::from_rotation_z(v[0].to_radians()),
            "q" => {
                let r = Quat::from_xyzw(v[1], v[2], v[3], v[0]);
                let len = r.length();
                if len == 0.0 || !len.is_finite() {
                    return Err(
                        "quaternion is zero (expected q W X Y Z with a non-zero length)".into(),
                    );
                }
                r / len
            }
            _ => {
                let axis = Vec3::new(v[1], v[2], v[3]);
                let len = axis.length();
                if len == 0.0 || !len.is_finite() {
                    return Err(
                        "rotation axis is zero (expected a DEG AX AY AZ with a non-zero axis)"
                            .into(),
                    );
                }
                Quat::from_axis_angle(axis / len, v[0].to_radians())
            }
        };
        q = (q * next).normalize();
        rest = &after[n..];
    }
    Ok(q)
}

/// A shape's bounds `lo..hi` must be finite: finite inputs can still reach past the
/// largest `f32` (a centre plus a radius, a corner plus a size).
pub(super) fn finite_extent(what: &str, lo: Vec3, hi: Vec3) -> Result<(), Msg> {
    if lo.is_finite() && hi.is_finite() {
        return Ok(());
    }
    Err(format!(
        "the {what} reaches beyond the largest single-precision number (expected coordinates whose sums stay below 3.4e38)"
    ))
}
