//! Exactness of the alias draws, proven without sampling.
//!
//! For tables of 2^10…2^24 entries with random weights, each entry's
//! selection mass is computed from the table's columns and the sampler's
//! arithmetic over *all* inputs — column uniform over `N = 2^k` values,
//! `P(coin < t) = t / 2^32` for a threshold on the `2^(32−r)` grid — in
//! exact integer arithmetic, in linear time. It must equal the reported
//! pdf (to f64 rounding) and `w_i / Σw` (computed here, independently, in
//! f64) to within half a threshold step per column. That the sampler
//! really implements this arithmetic is checked at every threshold edge of
//! (a sample of) the columns, through both the `f32` and the `u64` API,
//! with inputs built by an independent inverse of the documented bit
//! layout.

use lumis_sampling::alias::AliasTable;
use lumis_sampling::rng::Pcg32;

/// Random weights: mostly uniform, some zeros, some spanning 1e-6..1e6.
fn weights(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Pcg32::new(seed, 3);
    (0..n)
        .map(|_| {
            let kind = rng.next_u32() % 16;
            let u = f64::from(rng.next_f32());
            match kind {
                0 => 0.0,
                1 => 10f64.powf(12.0 * u - 6.0),
                _ => u + 1e-3,
            }
        })
        .collect()
}

/// Exact mass of every entry in units of `1 / (N · 2^32)`, from the columns.
fn exact_units(table: &AliasTable) -> Vec<u64> {
    let mut units = vec![0u64; table.columns()];
    for c in 0..table.columns() {
        let (t, alias) = table.column(c).unwrap();
        units[c] += u64::from(t);
        units[alias as usize] += (1u64 << 32) - u64::from(t);
    }
    units
}

/// Inverse of the documented layout of `sample(u_column, u_coin)`: two
/// `f32`s on the 2^-24 grid whose bits give column `col` and whose coin
/// starts with the top `r` bits of `coin`.
fn f32_inputs(k: u32, col: u64, coin: u32) -> (f32, f32) {
    let to_f = |x: u64| (x as f64 / 16_777_216.0) as f32;
    if k <= 24 {
        let rest = 24 - k;
        let b = u64::from(coin >> 8);
        let extra = u64::from(coin & 0xff); // leftover bits of a, at the top of 8
        let low = if rest >= 8 {
            extra << (rest - 8)
        } else {
            extra >> (8 - rest)
        };
        (to_f((col << rest) | low), to_f(b))
    } else {
        let rest = 48 - k;
        let a = col >> (k - 24);
        let b = ((col & ((1 << (k - 24)) - 1)) << rest) | u64::from(coin >> (32 - rest));
        (to_f(a), to_f(b))
    }
}

fn check_edges(table: &AliasTable, k: u32, c: usize) {
    let (t, alias) = table.column(c).unwrap();
    let step = 1u32 << (32 - table.coin_bits());
    // sample_bits layout: column in the top k bits, coin in the next 32.
    let bits = |coin: u32| -> u64 {
        let hi = if k == 0 { 0 } else { (c as u64) << (64 - k) };
        hi | (u64::from(coin) << (32 - k))
    };
    let expect = |coin: u32| if coin < t { c } else { alias as usize };
    let mut coins = vec![0u32, !(step - 1)];
    if t > 0 {
        coins.push(t - step);
        coins.push(t);
    }
    for coin in coins {
        assert_eq!(
            table.sample_bits(bits(coin)),
            expect(coin),
            "bits: col {c} coin {coin}"
        );
        let (a, b) = f32_inputs(k, c as u64, coin);
        assert_eq!(
            table.sample(a, b),
            expect(coin),
            "f32: col {c} coin {coin} ({a}, {b})"
        );
    }
}

fn check_table(n: usize, seed: u64) {
    let w = weights(n, seed);
    let table = AliasTable::new(&w).unwrap();
    let cols = table.columns();
    assert_eq!(cols, n.next_power_of_two());
    let k = cols.trailing_zeros();
    let r = table.coin_bits();
    assert_eq!(r, 32.min(48 - k));
    let units = exact_units(&table);
    let denom = cols as f64 * 4_294_967_296.0;
    // Padding columns are never drawn.
    assert!(units[n..].iter().all(|&u| u == 0));
    assert_eq!(units.iter().sum::<u64>(), (cols as u64) << 32);

    // Compensated sum, so that the reference itself is accurate to ~ε.
    let (mut sum, mut comp) = (0.0f64, 0.0f64);
    for &x in &w {
        let t = sum + x;
        comp += if sum >= x {
            (sum - t) + x
        } else {
            (x - t) + sum
        };
        sum = t;
    }
    let sum = sum + comp;
    // One threshold step of one column, as a probability, plus f64 slack.
    let bound = 2f64.powi(-(r as i32)) / cols as f64 * (1.0 + 1e-9);
    let mut total_abs = 0.0f64;
    let mut worst_rel_full = 0.0f64; // over entries with q = N·p ≥ 1/2
    for i in 0..n {
        let mass = units[i] as f64 / denom;
        let reported = table.pdf_f64(i);
        assert!(
            (mass - reported).abs() <= 4.0 * f64::EPSILON * mass,
            "n={n} i={i}: exact {mass:e} vs reported {reported:e}"
        );
        assert_eq!(table.pdf(i), reported as f32);
        let p = w[i] / sum;
        let err = (mass - p).abs();
        assert!(
            // f64 slack: the donor's remainder is updated once per column
            // it fills (≤ q_i times), each off by ≤ ε·q_i/2.
            err <= bound + p * (1e-15 + p * cols as f64 * f64::EPSILON),
            "n={n} i={i}: mass {mass:e} vs w/Σw {p:e} (error {err:e} > {bound:e})"
        );
        if w[i] == 0.0 {
            assert_eq!(units[i], 0, "zero weight {i} can be drawn");
        }
        total_abs += err;
        if p * cols as f64 >= 0.5 {
            worst_rel_full = worst_rel_full.max(err / p);
        }
    }
    // Total bias bound of an estimator dividing by w/Σw instead of the
    // reported pdf: at most one step per column.
    assert!(total_abs <= 2f64.powi(-(r as i32)) * (1.0 + 1e-6) + 1e-12);
    // Relative error ≤ 2^(1−r) for every entry of ordinary size (q ≥ 1/2):
    // at most one f32 ulp (≥ 2^-24 relative) up to 2^24 entries.
    assert!(
        worst_rel_full <= 2f64.powi(1 - r as i32) * (1.0 + 1e-9),
        "n={n}: relative error {worst_rel_full:e}"
    );

    // The sampler implements that arithmetic: threshold edges of every
    // column of small tables, of 4096 random columns of large ones.
    if cols <= 4096 {
        (0..cols).for_each(|c| check_edges(&table, k, c));
    } else {
        let mut rng = Pcg32::new(seed, 9);
        check_edges(&table, k, 0);
        check_edges(&table, k, cols - 1);
        for _ in 0..4096 {
            check_edges(&table, k, rng.next_u32() as usize & (cols - 1));
        }
    }
}

/// 2^10…2^24 entries (every size up to 2^20, then 2^22 and 2^24, to keep
/// the cost near 20 s of CPU: the construction is O(n log n)).
#[test]
fn exact_mass_power_of_two_sizes() {
    for k in (10..=20).chain([22, 24]) {
        check_table(1 << k, 100 + k as u64);
    }
}

#[test]
fn exact_mass_other_sizes() {
    for (i, n) in [
        1usize,
        2,
        3,
        5,
        1000,
        1025,
        3 << 12,
        (1 << 17) + 1,
        1_000_000,
    ]
    .into_iter()
    .enumerate()
    {
        check_table(n, 7 + i as u64);
    }
}

/// A table past 2^24 columns takes column bits from both uniforms; the
/// layout still splits the 48 bits between column and coin exactly.
/// Heavy (≈ 22 s CPU, 1 GB): run with `--ignored`.
#[test]
#[ignore = "22 s CPU and 1 GB; run with --ignored"]
fn exact_mass_past_f32_resolution() {
    check_table((1 << 24) + 1, 4242);
}

/// The seed's one-`f32` draw (`sample_one`) is quantised: at 2^20 entries
/// its coin has 4 bits. Its mass, computed exactly the same way, is far from
/// the pdf — the measurement that motivated the exact draw.
#[test]
fn one_uniform_draw_is_not_exact_for_large_tables() {
    let n = 1 << 20;
    let w = weights(n, 5);
    let table = AliasTable::new(&w).unwrap();
    // sample_one keeps the column iff (leftover 4 bits) << 28 < t.
    let mut units = vec![0u128; n];
    for c in 0..n {
        let (t, alias) = table.column(c).unwrap();
        let keep = u128::from(t.div_ceil(1 << 28)).min(16) << 28;
        units[c] += keep;
        units[alias as usize] += (1u128 << 32) - keep;
        if c % 65_537 == 0 {
            // ...and sample_one does implement that arithmetic.
            for j in 0..16u64 {
                let u = ((c as u64 * 16 + j) as f64 / 16_777_216.0) as f32;
                let expect = if (j << 28) < u64::from(t) {
                    c
                } else {
                    alias as usize
                };
                assert_eq!(table.sample_one(u), expect);
            }
        }
    }
    let worst = (0..n)
        .filter(|&i| w[i] > 0.0)
        .map(|i| (units[i] as f64 / (n as f64 * 4_294_967_296.0) / table.pdf_f64(i) - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(worst > 0.05, "{worst}");
}
