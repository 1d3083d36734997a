//! The 2D granular DEM engine: disks with translation and rotation, linear spring-dashpot contacts
//! with Coulomb friction and Cundall-Strack tangential history, plane walls, gravity,
//! velocity-Verlet integration and a cell-built Verlet neighbour list; sides periodic along x or
//! bounded by walls.
//!
//! Split after rapier: geometry ([`cells`], [`neighbors`]), dynamics ([`contact_law`], [`grains`],
//! [`walls`]), pipeline ([`world`], [`timestep`], [`monitor`]). A scene composes a [`world::Soil`]
//! with whatever other parts (a root, a rod) it needs and calls the step phases itself.

pub mod cells;
pub mod contact_law;
pub mod contacts;
pub mod crew;
pub mod grains;
pub mod material;
pub mod monitor;
pub mod neighbors;
pub mod periodic;
pub mod sleep;
pub mod split;
mod split_choice;
pub mod timestep;
pub mod verlet;
pub mod walls;
pub mod world;

pub use contact_law::ContactLaw;
pub use grains::Grains;
pub use material::{MassModel, Material};
pub use periodic::PeriodicX;
pub use walls::Walls;
pub use world::Soil;

/// 2D vector, metres or m/s or N depending on context.
pub type Vec2 = [f64; 2];

/// The larger of `a` and `b` as one compare-and-select (a single `maxpd` in vectorized loops):
/// `f64::max`'s NaN rule costs a mask and blend per lane. Like `f64::max` it skips a NaN `b`.
#[inline(always)]
pub(crate) fn larger(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

/// `v` cut at `cuts` (increasing, from 0 to `v.len()`): pieces `cuts[s]..cuts[s + 1]`, lazily
/// (no allocation: the split step cuts its arrays several times a step).
pub(crate) fn cut<'a, T>(v: &'a [T], cuts: &[usize]) -> impl Iterator<Item = &'a [T]> {
    cuts.windows(2).scan(v, |rest, w| {
        let (piece, tail) = rest.split_at(w[1] - w[0]);
        *rest = tail;
        Some(piece)
    })
}

/// [`cut`] for mutable slices.
pub(crate) fn cut_mut<'a, T>(v: &'a mut [T], cuts: &[usize]) -> impl Iterator<Item = &'a mut [T]> {
    cuts.windows(2).scan(v, |rest, w| {
        let (piece, tail) = std::mem::take(rest).split_at_mut(w[1] - w[0]);
        *rest = tail;
        Some(piece)
    })
}
