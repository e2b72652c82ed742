//! The skin lists against a fresh search: the density pass on the same sorted particles,
//! and the naive all-pairs search once they have moved.

use super::*;
use crate::sim::density::density_pass_with;
use crate::sim::neighbours::naive_neighbours;
use proptest::prelude::*;

const H: f32 = 0.05;

fn lists_of(lists: &NeighbourLists, n: usize) -> Vec<Vec<u32>> {
    (0..n).map(|i| lists.of(i).to_vec()).collect()
}

fn bits(density: &[f32]) -> Vec<u32> {
    density.iter().map(|d| d.to_bits()).collect()
}

/// `raw` sorted by a grid whose cells fit the skin's reach, and that grid.
fn sorted(raw: &[(f32, f32, f32)], skin: &SkinLists) -> (Grid, Vec<Vec3>) {
    let mut grid = Grid::new(Vec3::ZERO, Vec3::new(0.4, 0.25, 0.5), skin.reach(H));
    let pos: Vec<Vec3> = raw.iter().map(|&(x, y, z)| Vec3::new(x, y, z)).collect();
    let (mut keys, mut perm) = (vec![0; pos.len()], Vec::new());
    grid.sort(&pos, &mut keys, &mut perm);
    (grid, perm.iter().map(|&p| pos[p as usize]).collect())
}

/// The density a fresh search gives: poly6 over the naive lists, in their ascending
/// order, the density pass's operations.
fn naive_density(pos: &[Vec3], lists: &[Vec<u32>], k: &Kernels, mass: f32) -> Vec<f32> {
    lists
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let mut sum = poly6_cube(k.h2);
            for &j in l {
                sum += poly6_cube(k.h2 - (pos[i] - pos[j as usize]).length_squared());
            }
            mass * k.poly6_coef * sum
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    /// A build gives the fresh density pass's lists and density bits on the same sorted
    /// particles, at every vector level this CPU runs, and the same skin lists at each.
    #[test]
    fn a_build_gives_the_density_pass_s_lists_and_bits(
        raw in prop::collection::vec((-0.05f32..0.45, -0.05f32..0.3, -0.05f32..0.6), 1..2500),
        ratio in 0.05f32..0.5,
    ) {
        let mut skin = SkinLists::new(ratio * H);
        let (grid, pos) = sorted(&raw, &skin);
        let kernels = Kernels::new(H);
        let never = StopCheck::never();
        let mut fresh = NeighbourLists::default();
        let mut fresh_density = vec![0.0; pos.len()];
        density_pass_with(Simd::Scalar, &grid, &pos, &kernels, 0.02, &mut fresh, &mut fresh_density, &never);
        let mut skins = Vec::new();
        for &scan in Simd::supported() {
            let mut exact = NeighbourLists::default();
            let mut density = vec![0.0; pos.len()];
            skin.build(scan, &grid, &pos, &kernels, 0.02, &mut exact, &mut density, &never);
            prop_assert!(lists_of(&exact, pos.len()) == lists_of(&fresh, pos.len()), "{:?} lists", scan);
            prop_assert!(bits(&density) == bits(&fresh_density), "{:?} density", scan);
            skins.push(skin.chunks.clone());
        }
        let reach = naive_neighbours(&pos, skin.reach(H));
        let built: Vec<Vec<u32>> = (0..pos.len()).map(|i| skins[0][i / CHUNK].of(i % CHUNK).to_vec()).collect();
        prop_assert_eq!(built, reach);
        for s in &skins[1..] {
            let same = s.iter().zip(&skins[0]).all(|(a, b)| a.indices == b.indices && a.offsets == b.offsets);
            prop_assert!(same, "a vector level's skin lists differ");
        }
    }

    /// After every particle moved less than s/2 (and the build's check says so), a filter
    /// gives the naive search's lists of the new positions and their density bits.
    #[test]
    fn a_filter_after_moves_under_half_the_skin_gives_a_fresh_search(
        raw in prop::collection::vec((-0.05f32..0.45, -0.05f32..0.3, -0.05f32..0.6), 1..2500),
        moves in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 2500),
        ratio in 0.05f32..0.5,
    ) {
        let mut skin = SkinLists::new(ratio * H);
        let (grid, pos) = sorted(&raw, &skin);
        let kernels = Kernels::new(H);
        let never = StopCheck::never();
        let mut exact = NeighbourLists::default();
        let mut density = vec![0.0; pos.len()];
        skin.build(Simd::detect(), &grid, &pos, &kernels, 0.02, &mut exact, &mut density, &never);
        // Each move is at most 0.28 s per axis: under 0.49 s in all.
        let moved: Vec<Vec3> = pos
            .iter()
            .zip(&moves)
            .map(|(&x, &(a, b, c))| x + Vec3::new(a, b, c) * (0.28 * skin.skin))
            .collect();
        let farthest = moved.iter().zip(skin.reference()).map(|(a, b)| (*a - *b).length_squared()).fold(0.0, f32::max);
        skin.note_moved(farthest);
        prop_assert!(!skin.must_rebuild(false, pos.len()));
        let naive = naive_neighbours(&moved, H);
        let expected = bits(&naive_density(&moved, &naive, &kernels, 0.02));
        for &scan in Simd::supported() {
            skin.filter(scan, &moved, &kernels, 0.02, &mut exact, &mut density, &never);
            prop_assert!(lists_of(&exact, moved.len()) == naive, "{:?} lists", scan);
            prop_assert!(bits(&density) == expected, "{:?} density", scan);
        }
    }
}

#[test]
fn a_move_of_half_the_skin_a_new_count_or_a_new_frame_rebuilds() {
    let raw: Vec<(f32, f32, f32)> = (0..400)
        .map(|i| {
            let f = i as f32;
            (
                (f * 0.37).fract() * 0.4,
                (f * 0.61).fract() * 0.25,
                (f * 0.11).fract() * 0.5,
            )
        })
        .collect();
    let mut skin = SkinLists::new(0.2 * H);
    assert!(skin.must_rebuild(false, raw.len()), "never built");
    let (grid, pos) = sorted(&raw, &skin);
    let (mut exact, mut density) = (NeighbourLists::default(), vec![0.0; pos.len()]);
    let kernels = Kernels::new(H);
    let never = StopCheck::never();
    skin.build(
        Simd::detect(),
        &grid,
        &pos,
        &kernels,
        0.02,
        &mut exact,
        &mut density,
        &never,
    );
    assert!(!skin.must_rebuild(false, pos.len()));
    assert!(
        skin.must_rebuild(true, pos.len()),
        "a frame's first substep"
    );
    assert!(
        skin.must_rebuild(false, pos.len() + 1),
        "an emitted particle"
    );
    skin.note_moved((0.45 * skin.skin).powi(2));
    assert!(!skin.must_rebuild(false, pos.len()));
    skin.note_moved((0.5 * skin.skin).powi(2));
    assert!(skin.must_rebuild(false, pos.len()), "half the skin");
    skin.build(
        Simd::detect(),
        &grid,
        &pos,
        &kernels,
        0.02,
        &mut exact,
        &mut density,
        &never,
    );
    assert!(
        !skin.must_rebuild(false, pos.len()),
        "a build clears the move"
    );
    skin.note_moved(f32::NAN);
    assert!(skin.must_rebuild(false, pos.len()), "a non-finite move");
    skin.build(
        Simd::detect(),
        &grid,
        &pos,
        &kernels,
        0.02,
        &mut exact,
        &mut density,
        &never,
    );
    skin.invalidate();
    assert!(skin.must_rebuild(false, pos.len()), "a stopped build");
}
