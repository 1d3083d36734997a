//! Grain frames of growth files (issue 13, item 1): the per-grain contact-force sums against
//! hand-computed spring forces, which root frames get a grain frame, and that the frames survive a
//! file round trip and a resume exactly.

mod common;

use rootdem::engine::{ContactLaw, Walls};
use rootdem::scenes::grow::Growth;
use rootdem::scenes::grow::file::{read_growth, write_growth};

/// Two grains overlapping by δ along an arbitrary direction, a third alone, a fourth pressed
/// into the floor by δ_w: no tangential history, so |f| = k_n δ on both grains of the pair,
/// k_n δ_w on the fourth, 0 on the third; rotating the pair changes nothing.
#[test]
fn contact_force_sums_are_the_spring_forces() {
    let r = 1e-3;
    let kn = ContactLaw::default().kn_n_per_m;
    let (delta, delta_w) = (2e-6, 5e-6);
    for angle in [0.0f64, 0.7, 2.9] {
        let (c, s) = (angle.cos(), angle.sin());
        let d = 2.0 * r - delta;
        let a = [0.05, 0.05];
        let walls = Walls {
            left_x_m: None,
            right_x_m: None,
            bottom_y_m: Some(0.0),
            top_y_m: None,
        };
        let soil = common::resting_soil(
            vec![
                a,
                [a[0] + d * c, a[1] + d * s],
                [0.09, 0.09],
                [0.01, r - delta_w],
            ],
            r,
            Some(walls),
        );
        let f = soil.contact_force_sums();
        let close = |x: f64, want: f64| (x - want).abs() <= 1e-9 * want.max(1e-30);
        assert!(
            close(f[0], kn * delta),
            "angle {angle}: {} vs {}",
            f[0],
            kn * delta
        );
        assert!(close(f[1], kn * delta), "angle {angle}: {}", f[1]);
        assert_eq!(f[2], 0.0);
        assert!(
            close(f[3], kn * delta_w),
            "wall: {} vs {}",
            f[3],
            kn * delta_w
        );
    }
}

/// A root grows into a loose column of grains it pushes (so they move).
fn scene(every: u64) -> Growth {
    let pos: Vec<[f64; 2]> = (0..4)
        .map(|k| [0.2e-3, -4.0e-3 - 3.2e-3 * k as f64])
        .collect();
    common::root_into_grains(pos, 1.5e-3, 6e-3, every)
}

#[test]
fn grain_frames_follow_the_root_frames_and_the_setting() {
    let mut all = scene(1);
    common::finish(&mut all);
    let n = all.soil.grains.len();
    let gf = &all.grain_frames;
    let frames = all.frames.len();
    assert!(frames >= 5, "{frames} root frames");
    assert_eq!(gf.root_frame, (0..frames as u64).collect::<Vec<_>>());
    assert_eq!(gf.position.len(), frames * n);
    assert_eq!(gf.contact_force_n.len(), frames * n);
    // Frame times increase strictly (no repeated final frame).
    assert!(all.frames.windows(2).all(|w| w[0].time_s < w[1].time_s));
    // The last grain frame is the final state; the first is the initial one, and grains moved.
    assert_eq!(&gf.position[(frames - 1) * n..], &all.soil.grains.pos[..]);
    assert_eq!(&gf.velocity[(frames - 1) * n..], &all.soil.grains.vel[..]);
    let start = scene(1);
    assert_eq!(&gf.position[..n], &start.soil.grains.pos[..]);
    assert_ne!(&gf.position[..n], &all.soil.grains.pos[..]);

    let mut thin = scene(3);
    common::finish(&mut thin);
    let want: Vec<u64> = (0..frames as u64)
        .filter(|k| k % 3 == 0 || *k == frames as u64 - 1)
        .collect();
    assert_eq!(thin.grain_frames.root_frame, want);
    let mut none = scene(0);
    common::finish(&mut none);
    assert!(none.grain_frames.root_frame.is_empty() && none.grain_frames.position.is_empty());
    // Recording is output only: the trajectory is the same whatever the setting.
    assert_eq!(none.soil.grains.pos, all.soil.grains.pos);
}

#[test]
fn grain_frames_survive_a_file_round_trip_and_a_resume() {
    let mut whole = scene(1);
    common::finish(&mut whole);
    let dir = common::tmpdir("round-trip");
    let path = dir.join("part.h5");
    let mut part = scene(1);
    part.advance(40_000).unwrap();
    assert!(!part.done);
    write_growth(&path, &part, &Vec::new(), &Vec::new()).unwrap();
    let mut resumed = read_growth(&path).unwrap();
    assert_eq!(resumed.grain_frames, part.grain_frames);
    common::finish(&mut resumed);
    assert_eq!(resumed.grain_frames, whole.grain_frames);
}
