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
//! **Exact draws (fixed-point thresholds over a power-of-two table).** The
//! table has `N = 2^k ≥ n` columns (`n` rounded up to a power of two; the
//! padding entries have weight 0). A draw takes the column from `k`
//! uniform *bits* — exactly uniform, probability `1/N` — and a 32-bit
//! integer coin `c` from independent bits; it keeps the column iff
//! `c < t`, with the column's threshold `t` a multiple of `2^(32−r)`, so
//! that `P(keep) = t / 2^32` **exactly** whenever the top `r` bits of the
//! coin are uniform. `r = min(32, 48 − k)`: the two `f32` uniforms of
//! [`sample`](AliasTable::sample) carry 48 bits together (24 each on the
//! `2^-24` grid of [`Pcg32::next_f32`](crate::rng::Pcg32::next_f32), or
//! `⌊u·2^24⌋` of any uniform real), `k` of which pick the column.
//! [`sample_bits`](AliasTable::sample_bits) takes a `u64` (column = top `k`
//! bits, coin = the next 32).
//!
//! Each threshold is rounded to its grid *during* the construction (down or
//! up, whichever keeps the running sum of rounding errors within half a
//! step: error diffusion) and the donor is charged the rounded complement,
//! so round-off never accumulates:
//! entry `i` is drawn with probability exactly
//! `P_i = (t_i + Σ_{j: alias_j = i} (2^32 − t_j)) / (N · 2^32)`
//! (a full column is stored as `t = 0` aliasing itself), and
//! `|P_i − w_i/Σw| < 2^-r / N` (one step of one column). [`pdf`](AliasTable::pdf) and
//! [`pdf_f64`](AliasTable::pdf_f64) report `P_i` itself (computed once,
//! in a linear pass over the columns), so an estimator that divides by the
//! reported pdf is unbiased to `f64` rounding for any table size up to
//! 2^32. (The seed's draw `x = u·n`, column `⌊x⌋`, coin `x − ⌊x⌋` from one
//! `f32` was off by 2.3 % at 2^16 entries and 33 % at 2^20.)
//!
//! **Zero-weight entries are never returned**: their threshold is 0
//! (`c < 0` is impossible) and every alias points at an entry that was
//! over-full, hence positive. An entry so light that its threshold rounds
//! to 0 is never returned either, and its reported pdf is exactly 0; every
//! index that can be returned has `pdf(i) ≥ 2^-16 / N > 0`.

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

/// Σ x with Neumaier's compensated summation (error ≈ 2ε·Σ|x|, independent
/// of the count).
fn neumaier_sum(xs: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut comp) = (0.0f64, 0.0f64);
    for x in xs {
        let t = sum + x;
        comp += if sum.abs() >= x.abs() {
            (sum - t) + x
        } else {
            (x - t) + sum
        };
        sum = t;
    }
    sum + comp
}

/// One column of the table: keep the column's own index if the 32-bit coin
/// is below `threshold`, otherwise take `alias`. 8 bytes, so a sample
/// touches one cache line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Bin {
    threshold: u32,
    alias: u32,
}

/// `2^32` as `f64`: one column's worth of coin values.
const COIN_RANGE: f64 = 4_294_967_296.0;
/// `2^24`: resolution of an `f32` uniform on `[0, 1)`.
const F32_GRID: f64 = 16_777_216.0;

/// `⌊u · 2^24⌋` clamped to `0..2^24`: the 24 uniform bits of an `f32`
/// uniform (exact on the `2^-24` grid; NaN and negatives map to 0).
#[inline]
fn bits24(u: f32) -> u32 {
    // `as` saturates (NaN → 0), the min covers u ≥ 1.
    ((f64::from(u) * F32_GRID) as u32).min((1 << 24) - 1)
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
    /// `N = 2^k ≥ n` columns.
    bins: Vec<Bin>,
    /// The exact selection probability `P_i` of each of the `n` entries
    /// (see the module docs), in `f64`.
    prob: Vec<f64>,
    total: f64,
    /// `k = log2 N`.
    log2_cols: u32,
    /// `r`: thresholds are multiples of `2^(32 − r)`.
    coin_bits: u32,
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
        let cols = n.next_power_of_two();
        let log2_cols = cols.trailing_zeros();
        let coin_bits = 32.min(48 - log2_cols);
        // Threshold grid: multiples of 2^(32 − r) coin values.
        let step = f64::from(1u32 << (32 - coin_bits));

        // Scale by the largest weight first: the scaled sum lies in [1, n],
        // so it cannot overflow even when the raw sum would.
        // Compensated (Neumaier) sum: a naive sum's relative error grows
        // like n·ε, which, times q·2^32, would exceed a threshold step
        // for heavy entries of large tables.
        let scaled_sum = neumaier_sum(weights.iter().map(|&w| w / max_w));
        let total = scaled_sum * max_w; // may be +inf for weights near f64::MAX
        let nf = cols as f64;
        // q_i = N · w_i / Σw. The `w > 0` test maps −0.0 to +0.0: its sign
        // bit would sort it as the largest key below. Padding columns
        // (i ≥ n) have q = 0.
        let q_of = |i: usize| -> f64 {
            match weights.get(i) {
                Some(&w) if w > 0.0 => (w / max_w) / scaled_sum * nf,
                _ => 0.0,
            }
        };
        // Sort by q (non-negative, so the IEEE bit pattern orders like the
        // value), ties by index. The key carries q itself, so the pairing
        // loop never reads a q array at random positions.
        let mut order: Vec<(u64, u32)> = (0..cols).map(|i| (q_of(i).to_bits(), i as u32)).collect();
        order.sort_unstable();
        let split = order.partition_point(|&(bits, _)| f64::from_bits(bits) < 1.0);
        // Entries never touched are consumed straight from the sorted array
        // (under-full from the front, over-full from the back); only donors
        // whose remainder changed go through a heap to be re-ranked. Same
        // pairing as one heap per class, at a fraction of the cost.
        let mut next_small = 0usize; // order[next_small..split] untouched under-full
        let mut next_large = cols; // order[split..next_large] untouched over-full
        let mut small_heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::new();
        let mut large_heap: BinaryHeap<(u64, u32)> = BinaryHeap::new();

        // `alias == u32::MAX` marks a column not yet assigned.
        const UNSET: u32 = u32::MAX;
        let mut carry = 0.0f64; // Σ (rounded − exact) thresholds so far, in steps
        let mut bins = vec![
            Bin {
                threshold: 0,
                alias: UNSET
            };
            cols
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
                // round-off and handled below. (A lone entry drawn from
                // the other class is left unassigned too.)
                break;
            };
            let (qs, ql) = (f64::from_bits(qs), f64::from_bits(ql));
            // Round q_s to the threshold grid now, and charge the donor
            // exactly the rounded complement, so that the only error in
            // any entry's mass is the rounding of its own final threshold.
            // Error diffusion: floor or ceil, whichever keeps the running
            // sum of rounding errors `carry` within half a step, so that
            // the entries left over at the end (which absorb it) are off by
            // at most half a step too.
            let x = qs * COIN_RANGE / step;
            let t_steps = if x.floor() - x + carry >= -0.5 {
                x.floor()
            } else {
                x.ceil()
            };
            carry += t_steps - x;
            let t = t_steps * step;
            bins[s as usize] = if t >= COIN_RANGE {
                // Full up to the grid: keep always (stored as self-alias).
                Bin {
                    threshold: 0,
                    alias: s,
                }
            } else {
                Bin {
                    threshold: t as u32,
                    alias: l,
                }
            };
            let kept = t.min(COIN_RANGE) / COIN_RANGE; // exact in f64
            // Donate 1 − kept; (q_l − 1) + kept loses less precision than
            // q_l − (1 − kept) when kept is tiny. Clamp round-off below 0 so
            // the key stays a valid non-negative bit pattern.
            let rest = ((ql - 1.0) + kept).max(0.0);
            if rest < 1.0 {
                small_heap.push(Reverse((rest.to_bits(), l)));
            } else {
                large_heap.push((rest.to_bits(), l));
            }
        }
        // Leftovers: full up to round-off. A zero-weight leftover (only
        // possible through round-off) never keeps its column.
        for (i, bin) in bins.iter_mut().enumerate() {
            if bin.alias == UNSET {
                *bin = if weights.get(i).is_some_and(|&w| w > 0.0) {
                    Bin {
                        threshold: 0,
                        alias: i as u32,
                    }
                } else {
                    Bin {
                        threshold: 0,
                        alias: max_i as u32,
                    }
                };
            }
            debug_assert!(weights[bin.alias as usize] > 0.0);
            debug_assert!(weights.get(i).is_some_and(|&w| w > 0.0) || bin.threshold == 0);
        }
        // The exact probability of each entry, from the columns.
        let mut prob = vec![0.0f64; n];
        for (i, bin) in bins.iter().enumerate() {
            let t = f64::from(bin.threshold);
            if t > 0.0 {
                prob[i] += t;
            }
            prob[bin.alias as usize] += COIN_RANGE - t;
        }
        let scale = 1.0 / (nf * COIN_RANGE);
        for p in &mut prob {
            *p *= scale;
        }
        Ok(Self {
            bins,
            prob,
            total,
            log2_cols,
            coin_bits,
        })
    }

    /// Number of entries `n`.
    #[inline]
    #[must_use]
    pub fn len(&self) -> usize {
        self.prob.len()
    }

    /// Always `false`: a table cannot be built from no weights.
    #[inline]
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.prob.is_empty()
    }

    /// Sum of the weights the table was built from, `Σw` (computed as
    /// `max_w · Σ(w/max_w)`; `+inf` only if the true sum exceeds `f64::MAX`).
    #[inline]
    #[must_use]
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability `P_i` with which the draws return index `i` (equal to
    /// `w_i / Σw` within `2^-r/N`, see the module docs), as `f32`
    /// (0 out of range).
    #[inline]
    #[must_use]
    pub fn pdf(&self, i: usize) -> f32 {
        self.prob.get(i).map_or(0.0, |&p| p as f32)
    }

    /// Probability `P_i` of index `i` in full `f64` precision (0 out of
    /// range).
    #[inline]
    #[must_use]
    pub fn pdf_f64(&self, i: usize) -> f64 {
        self.prob.get(i).copied().unwrap_or(0.0)
    }

    /// Number of columns `N = 2^k` (`len()` rounded up to a power of two).
    #[inline]
    #[must_use]
    pub fn columns(&self) -> usize {
        self.bins.len()
    }

    /// `r`: how many leading bits of the 32-bit coin the thresholds use
    /// (`min(32, 48 − k)`); every threshold is a multiple of `2^(32 − r)`.
    #[inline]
    #[must_use]
    pub fn coin_bits(&self) -> u32 {
        self.coin_bits
    }

    /// Column `c` as `(threshold, alias)`: a draw landing in column `c`
    /// returns `c` if its 32-bit coin is `< threshold`, else `alias`
    /// (`None` out of range). For tests and diagnostics.
    #[inline]
    #[must_use]
    pub fn column(&self, c: usize) -> Option<(u32, u32)> {
        self.bins.get(c).map(|b| (b.threshold, b.alias))
    }

    #[inline]
    fn pick(&self, col: usize, coin: u32) -> usize {
        let bin = self.bins[col];
        if coin < bin.threshold {
            col
        } else {
            bin.alias as usize
        }
    }

    /// Exact draw from 64 uniform bits: the column is the top `k` bits of
    /// `x`, the coin the next 32. Returns `i` with probability exactly
    /// [`pdf_f64`](Self::pdf_f64)`(i)` when `x` is uniform (it suffices
    /// that its top `k + r` bits are), for any table size.
    #[inline]
    #[must_use]
    pub fn sample_bits(&self, x: u64) -> usize {
        let k = self.log2_cols;
        let col = x.checked_shr(64 - k).unwrap_or(0) as usize;
        let coin = ((x << k) >> 32) as u32;
        self.pick(col, coin)
    }

    /// Samples an index from two independent uniforms in `[0, 1)`, with
    /// probability exactly [`pdf_f64`](Self::pdf_f64)`(i)` (`≈ w_i / Σw`)
    /// for any table size up to 2^32.
    ///
    /// Each uniform gives 24 bits, `a = ⌊u_column·2^24⌋`, `b = ⌊u_coin·2^24⌋`;
    /// the column is the top `k` bits of the 48-bit string `a‖b`; the coin's
    /// leading bits are `b` followed by `a`'s bits left over below the column
    /// (for `k ≤ 24`), or the bits of `b` below the column (for `k > 24`):
    /// `r` uniform bits, which is all a threshold uses. Any input, even outside
    /// `[0, 1)` or NaN, returns an index in range with positive weight.
    #[inline]
    #[must_use]
    pub fn sample(&self, u_column: f32, u_coin: f32) -> usize {
        let (a, b) = (bits24(u_column), bits24(u_coin));
        let k = self.log2_cols;
        let (col, coin) = if k <= 24 {
            let rest = 24 - k; // bits of `a` below the column
            let low = a & ((1u32 << rest) - 1);
            let extra = if rest >= 8 {
                low >> (rest - 8)
            } else {
                low << (8 - rest)
            };
            ((a >> rest) as usize, (b << 8) | extra)
        } else {
            let rest = 48 - k; // bits of `b` below the column
            let col = ((a as usize) << (k - 24)) | (b >> rest) as usize;
            let low = b & ((1u32 << rest) - 1);
            (col, low << (32 - rest))
        };
        self.pick(col, coin)
    }

    /// Samples an index from a single uniform `u ∈ [0, 1)`: the column is
    /// the top `k` of its 24 bits and the coin the remaining `24 − k`.
    ///
    /// **Not exact for tables of more than a few entries**: the coin has
    /// only `24 − k` bits, so each column's split is quantised to steps of
    /// `2^(k−24)` (about `n·2⁻²⁴` relative). A single `f32` cannot carry an
    /// exact draw; use [`sample`](Self::sample) (two uniforms) or
    /// [`sample_bits`](Self::sample_bits), which are exact for any size.
    /// Kept for callers with tiny tables. The result is always in range and
    /// never a zero-weight entry.
    #[inline]
    #[must_use]
    pub fn sample_one(&self, u: f32) -> usize {
        let a = bits24(u);
        let k = self.log2_cols.min(24);
        let rest = 24 - k;
        let col = ((a >> rest) as usize).min(self.bins.len() - 1);
        let low = a & ((1u32 << rest) - 1);
        let coin = if rest == 0 { 0 } else { low << (32 - rest) };
        self.pick(col, coin)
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
