//! Walker's alias method: O(1) sampling of a discrete distribution.
//!
//! Built here by the *sort-based* variant of Vose's construction (Vose
//! 1991, "A Linear Algorithm for Generating Random Numbers with a Given
//! Distribution"; the sort-based pairing as described for light sampling
//! in the seed text, O(n log n)):
//!
//! 1. Normalise: `q_i = n · w_i / Σw` (in `f64`, after dividing by the
//!    largest weight so that weights spanning 1e-30..1e30 neither overflow
//!    nor flush to zero). Column `i` is *under-full* if `q_i < 1`, else
//!    *over-full*.
//! 2. Sort the entries by `q` (ties by index, so the table is deterministic).
//! 3. Repeatedly pair the **smallest** under-full entry `s` with the
//!    **largest** over-full entry `l`: column `s` keeps threshold `q_s` and
//!    aliases to `l`; `l` donates `1 − q_s`, i.e. `q_l ← (q_l − 1) + q_s`,
//!    and is re-ranked as under- or over-full. Both sets are kept as binary
//!    heaps seeded from the sorted order, because a donor's remainder must be
//!    re-ranked. Pairing the extremes keeps the donor's remainder as far
//!    from zero as possible, which limits round-off.
//! 4. Columns left over (exactly-full, or off by round-off) get threshold 1
//!    and alias themselves — **only if their own weight is positive**; a
//!    zero-weight leftover gets threshold 0 and aliases the heaviest entry.
//!
//! Sampling picks column `⌊u·n⌋` uniformly and keeps it if the coin is
//! below its threshold, else takes its alias. The probability of index `i`
//! is `(q_i + Σ_{j: alias_j = i} (1 − q_j)) / n = w_i / Σw`.
//!
//! **Zero-weight entries are never returned**: their threshold is exactly 0
//! (and `coin < 0` is impossible) and every alias points at an entry that
//! was over-full, hence positive. Likewise any positive entry whose `f32`
//! probability [`pdf`](AliasTable::pdf) would underflow to 0 is given
//! threshold 0, so every index that can be returned has `pdf(i) > 0` and an
//! estimator never divides by zero (the bias is below 1e-38).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fmt;

/// Why an [`AliasTable`] could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AliasError {
    /// No weights were given.
    Empty,
    /// Every weight is zero, so there is no distribution to sample.
    AllZero,
    /// A weight is negative.
    Negative {
        /// Index of the offending weight.
        index: usize,
        /// Its value.
        weight: f64,
    },
    /// A weight is NaN or infinite.
    NotFinite {
        /// Index of the offending weight.
        index: usize,
        /// Its value.
        weight: f64,
    },
    /// More than `u32::MAX` entries (aliases are stored as `u32`).
    TooLarge {
        /// Number of weights given.
        len: usize,
    },
}

impl fmt::Display for AliasError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => write!(f, "alias table: no weights given"),
            Self::AllZero => write!(f, "alias table: all weights are zero"),
            Self::Negative { index, weight } => {
                write!(f, "alias table: weight {index} is negative ({weight})")
            }
            Self::NotFinite { index, weight } => {
                write!(f, "alias table: weight {index} is not finite ({weight})")
            }
            Self::TooLarge { len } => write!(
                f,
                "alias table: {len} weights exceed the limit of {}",
                u32::MAX
            ),
        }
    }
}

impl std::error::Error for AliasError {}

/// One column of the table: keep the column's own index if the coin is
/// below `threshold`, otherwise take `alias`. 8 bytes, so a sample touches
/// one cache line.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bin {
    threshold: f32,
    alias: u32,
}

/// A discrete distribution over `0..len()` with probability `w_i / Σw`,
/// sampled in O(1).
///
/// ```
/// use lumis_sampling::alias::AliasTable;
/// let table = AliasTable::new(&[1.0, 0.0, 3.0]).unwrap();
/// assert_eq!(table.len(), 3);
/// assert_eq!(table.pdf(2), 0.75);
/// assert_eq!(table.total(), 4.0);
/// let i = table.sample(0.3, 0.9);
/// assert!(i == 0 || i == 2); // never the zero-weight entry
/// let j = table.sample_one(0.99999994);
/// assert!(j < 3);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct AliasTable {
    bins: Vec<Bin>,
    /// `w_i / Σw` in `f64`.
    prob: Vec<f64>,
    total: f64,
}

impl AliasTable {
    /// Builds the table from non-negative finite weights (they need not be
    /// normalised) in O(n log n); see the [module docs](self) for the
    /// construction.
    ///
    /// # Errors
    /// [`AliasError`] for an empty slice, all-zero weights, a negative,
    /// NaN or infinite weight, or more than `u32::MAX` weights.
    pub fn new(weights: &[f64]) -> Result<Self, AliasError> {
        let n = weights.len();
        if n == 0 {
            return Err(AliasError::Empty);
        }
        if u32::try_from(n).is_err() {
            return Err(AliasError::TooLarge { len: n });
        }
        let mut max_w = 0.0f64;
        let mut max_i = 0usize;
        for (index, &weight) in weights.iter().enumerate() {
            if !weight.is_finite() {
                return Err(AliasError::NotFinite { index, weight });
            }
            if weight < 0.0 {
                return Err(AliasError::Negative { index, weight });
            }
            if weight > max_w {
                max_w = weight;
                max_i = index;
            }
        }
        if max_w == 0.0 {
            return Err(AliasError::AllZero);
        }

        // Scale by the largest weight first: the scaled sum lies in [1, n],
        // so it cannot overflow even when the raw sum would.
        let scaled_sum: f64 = weights.iter().map(|&w| w / max_w).sum();
        let total = scaled_sum * max_w; // may be +inf for weights near f64::MAX
        // `w > 0` test maps −0.0 to +0.0: its sign bit would sort it as the
        // largest key below.
        let prob: Vec<f64> = weights
            .iter()
            .map(|&w| {
                if w > 0.0 {
                    (w / max_w) / scaled_sum
                } else {
                    0.0
                }
            })
            .collect();
        let nf = n as f64;
        // Sort by q (non-negative, so the IEEE bit pattern orders like the
        // value), ties by index. The key carries q itself, so the pairing
        // loop never reads a q array at random positions.
        let mut order: Vec<(u64, u32)> = prob
            .iter()
            .enumerate()
            .map(|(i, &p)| ((p * nf).to_bits(), i as u32))
            .collect();
        order.sort_unstable();
        let split = order.partition_point(|&(bits, _)| f64::from_bits(bits) < 1.0);
        // Entries never touched are consumed straight from the sorted array
        // (under-full from the front, over-full from the back); only donors
        // whose remainder changed go through a heap to be re-ranked. Same
        // pairing as one heap per class, at a fraction of the cost.
        let mut next_small = 0usize; // order[next_small..split] untouched under-full
        let mut next_large = n; // order[split..next_large] untouched over-full
        let mut small_heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::new();
        let mut large_heap: BinaryHeap<(u64, u32)> = BinaryHeap::new();

        // NaN threshold marks a column not yet assigned.
        let mut bins = vec![
            Bin {
                threshold: f32::NAN,
                alias: 0
            };
            n
        ];
        loop {
            // Smallest under-full entry.
            let s = match (order[next_small..split].first(), small_heap.peek()) {
                (Some(a), Some(Reverse(b))) if b < a => small_heap.pop().map(|Reverse(e)| e),
                (Some(&a), _) => {
                    next_small += 1;
                    Some(a)
                }
                (None, Some(_)) => small_heap.pop().map(|Reverse(e)| e),
                (None, None) => None,
            };
            // Largest over-full entry.
            let l = match (order[split..next_large].last(), large_heap.peek()) {
                (Some(a), Some(b)) if b > a => large_heap.pop(),
                (Some(&a), _) => {
                    next_large -= 1;
                    Some(a)
                }
                (None, Some(_)) => large_heap.pop(),
                (None, None) => None,
            };
            let (Some((qs, s)), Some((ql, l))) = (s, l) else {
                // One class is exhausted; what remains is full up to
                // round-off and handled below.
                break;
            };
            let (qs, ql) = (f64::from_bits(qs), f64::from_bits(ql));
            bins[s as usize] = Bin {
                threshold: qs as f32,
                alias: l,
            };
            // Donate 1 − q_s; (q_l − 1) + q_s loses less precision than
            // q_l − (1 − q_s) when q_s is tiny. Clamp round-off below 0 so
            // the key stays a valid non-negative bit pattern.
            let rest = ((ql - 1.0) + qs).max(0.0);
            if rest < 1.0 {
                small_heap.push(Reverse((rest.to_bits(), l)));
            } else {
                large_heap.push((rest.to_bits(), l));
            }
        }
        // Leftovers: full up to round-off.
        for (i, bin) in bins.iter_mut().enumerate() {
            if bin.threshold.is_nan() {
                *bin = if weights[i] > 0.0 {
                    Bin {
                        threshold: 1.0,
                        alias: i as u32,
                    }
                } else {
                    Bin {
                        threshold: 0.0,
                        alias: max_i as u32,
                    }
                };
            }
        }
        // Guarantee: only positive-probability entries are ever returned.
        for (i, bin) in bins.iter_mut().enumerate() {
            if weights[i] == 0.0 || (prob[i] as f32) == 0.0 {
                bin.threshold = 0.0;
            }
            debug_assert!(weights[bin.alias as usize] > 0.0);
        }
        Ok(Self { bins, prob, total })
    }

    /// Number of entries `n`.
    #[inline]
    #[must_use]
    pub fn len(&self) -> usize {
        self.bins.len()
    }

    /// Always `false`: a table cannot be built from no weights.
    #[inline]
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.bins.is_empty()
    }

    /// Sum of the weights the table was built from, `Σw` (computed as
    /// `max_w · Σ(w/max_w)`; `+inf` only if the true sum exceeds `f64::MAX`).
    #[inline]
    #[must_use]
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of index `i`, `w_i / Σw`, as `f32` (0 out of range).
    #[inline]
    #[must_use]
    pub fn pdf(&self, i: usize) -> f32 {
        self.prob.get(i).map_or(0.0, |&p| p as f32)
    }

    /// Probability of index `i`, `w_i / Σw`, in full `f64` precision
    /// (0 out of range).
    #[inline]
    #[must_use]
    pub fn pdf_f64(&self, i: usize) -> f64 {
        self.prob.get(i).copied().unwrap_or(0.0)
    }

    #[inline]
    fn column(&self, u: f64) -> (usize, f64) {
        // f64 so that u·n is exact for n < 2^29 and cannot round up to n;
        // the clamp covers u ≥ 1 (and NaN, which `as` maps to 0).
        let x = u * self.bins.len() as f64;
        let col = (x as usize).min(self.bins.len() - 1);
        (col, x - col as f64)
    }

    /// Samples an index with probability `w_i / Σw` from two independent
    /// uniforms in `[0, 1)`: `u_column` picks the column, `u_coin` decides
    /// between it and its alias. Any input, even outside `[0, 1)`, returns an
    /// index in range with positive weight.
    #[inline]
    #[must_use]
    pub fn sample(&self, u_column: f32, u_coin: f32) -> usize {
        let (col, _) = self.column(f64::from(u_column));
        let bin = self.bins[col];
        if u_coin < bin.threshold {
            col
        } else {
            bin.alias as usize
        }
    }

    /// Samples an index with probability `w_i / Σw` from a single uniform
    /// `u ∈ [0, 1)`: `x = u·n` (in `f64`, exact for `n < 2^29`); the column
    /// is `⌊x⌋` and the remainder `x − ⌊x⌋` serves as the coin.
    ///
    /// The column only needs `⌈log₂ n⌉` bits of `u`; a uniform `f32` from
    /// [`Pcg32::next_f32`](crate::rng::Pcg32::next_f32) carries 24, so the
    /// coin keeps `24 − ⌈log₂ n⌉` bits and each column's split is quantised
    /// to steps of `n·2⁻²⁴`. That is negligible for small tables (n ≤ 256
    /// leaves ≥ 16 bits), but for `n > 2^16` fewer than 8 bits remain and the
    /// probabilities are visibly quantised: **use [`sample`](Self::sample)
    /// with two uniforms for n > 2^16** (and preferably above 2^12). The
    /// result is always in range and never a zero-weight entry.
    #[inline]
    #[must_use]
    pub fn sample_one(&self, u: f32) -> usize {
        let (col, coin) = self.column(f64::from(u));
        let bin = self.bins[col];
        if coin < f64::from(bin.threshold) {
            col
        } else {
            bin.alias as usize
        }
    }

    /// [`sample`](Self::sample) together with the probability of the
    /// returned index (as [`pdf`](Self::pdf)), which is always positive.
    #[inline]
    #[must_use]
    pub fn sample_with_pdf(&self, u_column: f32, u_coin: f32) -> (usize, f32) {
        let i = self.sample(u_column, u_coin);
        (i, self.pdf(i))
    }
}
