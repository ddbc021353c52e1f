//! Cancellation while a pass is rendering: the result holds whole passes
//! only (it equals the uninterrupted render of as many passes, bit for bit),
//! and nothing on the film is NaN, whenever the cancel lands.

mod common;

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc;

use common::*;
use lumis_integrators::{Budget, IntegratorKind, Renderer, render};

/// Another thread raises `cancel` as soon as the first pass is reported,
/// i.e. while the second pass is rendering (a pass here takes milliseconds,
/// the hand-over microseconds); the test's assertions hold wherever it lands.
#[test]
fn cancel_from_another_thread_mid_pass_keeps_whole_passes() {
    let scene = cornell(Cornell::Glass);
    for (i, kind) in IntegratorKind::ALL.into_iter().enumerate() {
        let mut s = settings(kind, 48, 8, 40 + i as u64);
        s.threads = 2;
        let cancel = AtomicBool::new(false);
        let (tx, rx) = mpsc::channel::<()>();
        let r = std::thread::scope(|sc| {
            let cancel = &cancel;
            sc.spawn(move || {
                if rx.recv().is_ok() {
                    cancel.store(true, Ordering::Relaxed);
                }
            });
            let r = render(&scene, &s, Budget::Spp(1_000_000), cancel, |p| {
                if p.passes == 1 {
                    tx.send(()).unwrap();
                }
            });
            drop(tx);
            r
        })
        .unwrap();
        assert!(r.cancelled, "{kind}");
        assert!(r.spp >= 1, "{kind}");
        assert_eq!(r.passes, r.spp, "{kind}: a pass was cut");
        assert_finite(&r.image, &format!("{kind}, cancelled"));
        let whole = render_spp(&scene, s, r.spp);
        assert!(
            r.image == whole,
            "{kind}: the cancelled render is not the {}-pass render",
            r.spp
        );
        // Ray counts agree too (no tile of a cut pass was counted).
        let cancel = AtomicBool::new(false);
        let again = render(&scene, &s, Budget::Spp(r.spp), &cancel, |_| {}).unwrap();
        assert_eq!(r.counts, again.counts, "{kind}");
    }
}

/// Cancelling from the progress callback after n passes gives the n-pass
/// render: after the first pass (which goes alone), and after the chunk of
/// passes that follows it.
#[test]
fn cancel_from_the_callback_keeps_whole_passes() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let s = settings(IntegratorKind::Mis, 24, 6, 9);
    for report in [0u32, 1] {
        let cancel = AtomicBool::new(false);
        let (calls, at_cancel) = (AtomicU32::new(0), AtomicU32::new(0));
        let r = render(&scene, &s, Budget::Spp(50), &cancel, |p| {
            if calls.fetch_add(1, Ordering::Relaxed) == report {
                at_cancel.store(p.passes, Ordering::Relaxed);
                cancel.store(true, Ordering::Relaxed);
            }
        })
        .unwrap();
        let n = at_cancel.into_inner();
        assert_eq!(calls.into_inner(), report + 1);
        if report == 0 {
            assert_eq!(n, 1, "the first pass goes alone");
        } else {
            assert!(
                n > 2,
                "the second report closed a chunk of {} passes",
                n - 1
            );
        }
        // The whole spp budget is done in the second chunk: a cancel then
        // comes too late to cut anything.
        assert_eq!(r.cancelled, n < 50);
        assert_eq!((r.passes, r.spp), (n, n));
        assert!(r.image == render_spp(&scene, s, n));
    }
}

/// The tile-level cut of `Renderer::render_pass_cancellable` (kept for
/// callers that need a fast stop) leaves a correct per-pixel mean: a cut
/// before the first tile changes nothing, and the image stays finite.
#[test]
fn a_pass_cancelled_before_it_starts_changes_nothing() {
    let scene = cornell(Cornell::SmallLight { half: 0.2 });
    let s = settings(IntegratorKind::Nee, 24, 6, 9);
    let mut r = Renderer::new(&scene, s).unwrap();
    r.render_pass();
    r.render_pass();
    let before = r.image();
    let set = AtomicBool::new(true);
    assert!(!r.render_pass_cancellable(&set));
    assert_eq!(r.spp(), 2);
    assert!(r.image() == before);
    assert!(before == render_spp(&scene, s, 2));
}
