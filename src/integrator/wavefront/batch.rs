//! How a pass is cut into the wavefront's batches: runs of consecutive rows.

/// The most paths a batch aims at: consecutive rows are grouped until they hold at least
/// this many pixels, or a 32nd of the pass's pixels where that is fewer ([`batches`]).
/// Batches of a few rows fill the lanes and packets better than one row does and spread
/// the per-batch cost. Against one row per batch, one thread, callgrind: the dwarf
/// close-up (`tests/peer/dwarf-closeup.scn`, rows of 120, 16 passes) 2667.9 M → 2610.3 M
/// instructions (−2.2 %), the bundled scene at 80×60 (4 passes) 226.1 M → 220.1 M
/// (−2.7 %); CPU time, fastest of 5 interleaved: the close-up's 128 passes 2.29 → 2.18 s,
/// the bundled scene's 16 at 400×300 1.71 → 1.67 s. 2048 saved 0.5 % more instructions
/// than 512.
pub const BATCH_PATHS: usize = 512;

/// The fewest batches a pass is cut into where it has the pixels: a pass ends when its
/// last batch does, so with at least this many the threads of a workstation wait little
/// for each other at the pass's end, and adaptive sampling's last active pixels still
/// spread over them. (The dwarf close-up, 120×120, gets batches of four rows. Its 128
/// passes at 2 threads, wall time, 5 runs interleaved: 0.91–0.92 s with batches of one
/// row, 0.89 s of two (a 64th of the pass), 0.87 s of four (a 32nd), 0.86–0.87 s of five
/// (512 alone).) It costs small images some of the wider batches' gain: the bundled scene
/// at 80×60, 4 passes, 223.3 M instructions with batches of two rows against 220.1 M with
/// seven (512 alone), callgrind.
pub const MIN_BATCHES: usize = 32;

/// The batches of one pass: `rows` (film row, its columns), in order, cut into runs of
/// consecutive entries holding at least `min(BATCH_PATHS, pixels / MIN_BATCHES)` columns
/// each (at least one; the last run may hold fewer). A function of `rows` alone — of the
/// image size and, under adaptive sampling, of the active pixels — never of the thread
/// count, so an image keeps its bits on any number of threads.
pub fn batches<T: AsRef<[u32]>>(rows: &[(u32, T)]) -> Vec<std::ops::Range<usize>> {
    let pixels: usize = rows.iter().map(|(_, c)| c.as_ref().len()).sum();
    let size = (pixels / MIN_BATCHES).clamp(1, BATCH_PATHS);
    let mut out = Vec::new();
    let (mut start, mut paths) = (0, 0);
    for (i, (_, columns)) in rows.iter().enumerate() {
        paths += columns.as_ref().len();
        if paths >= size {
            out.push(start..i + 1);
            (start, paths) = (i + 1, 0);
        }
    }
    if start < rows.len() {
        out.push(start..rows.len());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows are grouped in order until a batch holds [`BATCH_PATHS`] columns (or a
    /// [`MIN_BATCHES`]th of the pass's, where that is fewer); the last batch takes what
    /// is left, and a row wider than that is a batch alone.
    #[test]
    fn batches_group_consecutive_rows_to_the_batch_size() {
        let rows = |widths: &[u32]| -> Vec<(u32, Vec<u32>)> {
            widths
                .iter()
                .enumerate()
                .map(|(y, &w)| (y as u32, (0..w).collect()))
                .collect()
        };
        assert_eq!((BATCH_PATHS, MIN_BATCHES), (512, 32));
        // A large pass: batches of 512.
        let mut widths = vec![120, 120, 120, 120, 600, 10, 502, 3];
        widths.resize(widths.len() + 32, 512);
        let b = batches(&rows(&widths));
        assert_eq!(b[..3], [0..5, 5..7, 7..9]);
        assert_eq!(b.len(), 3 + 31);
        // A small one (adaptive sampling's last pixels, say): 32 batches where it can.
        let small: Vec<_> = (0..33)
            .map(|i| 6 * i..6 * i + 6)
            .chain(std::iter::once(198..200))
            .collect();
        assert_eq!(batches(&rows(&[1; 200])), small);
        assert_eq!(batches(&rows(&[2, 0, 1])), vec![0..1, 1..3]);
        assert_eq!(
            batches::<Vec<u32>>(&[]),
            Vec::<std::ops::Range<usize>>::new()
        );
    }
}
