//! The run-time instruction sets of the wide-BVH traversal agree.

use glam::Vec3;
use lumis_geometry::test_util::bumpy_sphere;
use lumis_geometry::{Accel, Isa, Ray};
use lumis_sampling::rng::Pcg32;

#[test]
fn every_isa_gives_the_same_hits() {
    let mesh = bumpy_sphere(4, 0.05);
    let mut accel = Accel::build(&mesh);
    let best = Isa::detect();
    let mut rng = Pcg32::new(11, 0);
    let rays: Vec<Ray> = (0..3000)
        .map(|_| {
            let o = 2.0 * lumis_sampling::warp::square_to_uniform_sphere(rng.next_2d());
            let d = lumis_sampling::warp::square_to_uniform_sphere(rng.next_2d());
            // Half of them aimed inwards, half from inside.
            if rng.next_f32() < 0.5 {
                Ray::new(o, (0.3 * d - o).normalize())
            } else {
                Ray::new(0.2 * o, d)
            }
        })
        .collect();
    let answers = |a: &Accel| -> Vec<_> {
        rays.iter()
            .map(|r| (a.intersect(r), a.occluded(r)))
            .collect()
    };
    accel.set_isa(Isa::Portable);
    assert_eq!(accel.isa(), Isa::Portable);
    let portable = answers(&accel);
    let hits = portable.iter().filter(|(h, _)| h.is_some()).count();
    assert!(hits > 2000, "{hits}");
    for (h, o) in &portable {
        assert_eq!(h.is_some(), *o);
    }
    for isa in [Isa::Avx2, Isa::Avx512] {
        accel.set_isa(isa);
        assert!(accel.isa() != Isa::Avx512 || best == Isa::Avx512);
        assert_eq!(answers(&accel), portable, "{isa:?}");
    }
    // Sanity: a ray along an axis through the centre.
    assert!(accel.intersect(&Ray::new(Vec3::ZERO, Vec3::X)).is_some());
}
