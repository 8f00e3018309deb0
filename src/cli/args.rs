//! Value parsers shared by the subcommands' options.

use crate::scene;

/// A whole number of at least 1.
pub fn positive(s: &str) -> Result<u32, String> {
    match s.parse::<u32>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("'{s}' is not a whole number")),
    }
}

/// An image side: 1 to the largest the scene format allows.
pub fn image_side(s: &str) -> Result<u32, String> {
    let n = positive(s)?;
    if n as u64 > scene::MAX_SCREEN_SIDE {
        return Err(format!(
            "{n} is over the largest image side, {}",
            scene::MAX_SCREEN_SIDE
        ));
    }
    Ok(n)
}

/// `--max-file-size`: bytes, with an optional binary suffix K, M, G or T (e.g. `512M`).
pub fn file_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (digits, shift) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let shift = match c.to_ascii_uppercase() {
                'K' => 10,
                'M' => 20,
                'G' => 30,
                'T' => 40,
                _ => return Err(format!("'{s}': unknown unit '{c}' (expected K, M, G or T)")),
            };
            (&t[..i], shift)
        }
        _ => (t, 0),
    };
    let n: u64 = digits
        .parse()
        .map_err(|_| format!("'{s}' is not a size (expected bytes, e.g. 4096 or 512M)"))?;
    n.checked_mul(1u64 << shift)
        .filter(|&b| b > 0)
        .ok_or_else(|| format!("'{s}' is not a positive size that fits in 64 bits"))
}
