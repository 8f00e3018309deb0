//! Sets of pass indices: which passes a film or a state file holds.

use std::fmt;
use std::ops::Range;

use super::MAX_ERROR_GROUPS;

/// A set of pass indices as sorted, disjoint, non-adjacent half-open ranges.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PassSet {
    ranges: Vec<Range<u32>>,
}

impl PassSet {
    /// No passes.
    pub fn new() -> PassSet {
        PassSet::default()
    }

    /// The ranges, sorted.
    pub fn ranges(&self) -> &[Range<u32>] {
        &self.ranges
    }

    /// How many passes.
    pub fn count(&self) -> u64 {
        self.ranges.iter().map(|r| u64::from(r.end - r.start)).sum()
    }

    /// True if `pass` is in the set.
    pub fn contains(&self, pass: u32) -> bool {
        self.ranges.iter().any(|r| r.contains(&pass))
    }

    /// The first range that shares a pass with `r`, if any.
    pub fn overlap(&self, r: &Range<u32>) -> Option<Range<u32>> {
        self.ranges
            .iter()
            .find(|s| s.start < r.end && r.start < s.end)
            .cloned()
    }

    /// Adds the passes of `r`; `Err` with the range already held if they overlap.
    pub fn insert(&mut self, r: Range<u32>) -> Result<(), Range<u32>> {
        if r.is_empty() {
            return Ok(());
        }
        if let Some(o) = self.overlap(&r) {
            return Err(o);
        }
        let at = self.ranges.partition_point(|s| s.start < r.start);
        self.ranges.insert(at, r);
        // Join neighbours that touch.
        let mut joined: Vec<Range<u32>> = Vec::with_capacity(self.ranges.len());
        for s in self.ranges.drain(..) {
            match joined.last_mut() {
                Some(last) if last.end == s.start => last.end = s.end,
                _ => joined.push(s),
            }
        }
        self.ranges = joined;
        Ok(())
    }

    /// How many of the passes are in each of `k` error groups (pass `p` is in group
    /// `p mod k`): the first `k` entries, the others 0.
    ///
    /// # Panics
    /// If `k` is 0 or above [`MAX_ERROR_GROUPS`].
    pub fn count_by_group(&self, k: usize) -> [u64; MAX_ERROR_GROUPS] {
        assert!((1..=MAX_ERROR_GROUPS).contains(&k), "{k} error groups");
        let mut n = [0u64; MAX_ERROR_GROUPS];
        for r in &self.ranges {
            let (a, b) = (u64::from(r.start), u64::from(r.end));
            for (g, n) in n[..k].iter_mut().enumerate() {
                let g = g as u64;
                // Passes p in [a, b) with p ≡ g (mod k): ⌈(b − g)/k⌉ − ⌈(a − g)/k⌉, for p ≥ g.
                let upto = |x: u64| if x > g { (x - g).div_ceil(k as u64) } else { 0 };
                *n += upto(b) - upto(a);
            }
        }
        n
    }

    /// The passes of the set below `end`.
    pub fn below(&self, end: u32) -> PassSet {
        let ranges = self
            .ranges
            .iter()
            .filter(|r| r.start < end)
            .map(|r| r.start..r.end.min(end))
            .collect();
        PassSet { ranges }
    }

    /// `Some(n)` if the set is exactly the passes `0..n` (0 included: the empty set).
    pub fn prefix_end(&self) -> Option<u32> {
        match self.ranges.as_slice() {
            [] => Some(0),
            [r] if r.start == 0 => Some(r.end),
            _ => None,
        }
    }

    /// The passes of `0..total` that are not in the set.
    pub fn missing(&self, total: u32) -> PassSet {
        let mut out = PassSet::new();
        let mut next = 0;
        for r in &self.ranges {
            if r.start > next {
                out.ranges.push(next..r.start.min(total));
            }
            next = next.max(r.end);
        }
        if next < total {
            out.ranges.push(next..total);
        }
        out.ranges.retain(|r| !r.is_empty());
        out
    }
}

impl fmt::Display for PassSet {
    /// `0..16, 32..64` (half-open), or `none`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.ranges.is_empty() {
            return f.write_str("none");
        }
        for (i, r) in self.ranges.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{}..{}", r.start, r.end)?;
        }
        Ok(())
    }
}
