// Multi-indices of Cartesian expansions, shared by the crate and by its build script (which
// includes this file to generate the straight-line expansion kernels), so both agree on the
// order of the terms. Plain comments only: the file is included as items.

/// The multi-indices n = (n_x, n_y, n_z) with |n| ≤ `order`, ordered by degree, then by
/// n_x descending, then by n_y descending.
pub fn multi_indices(order: usize) -> Vec<[usize; 3]> {
    let mut terms = Vec::new();
    for degree in 0..=order {
        for a in (0..=degree).rev() {
            for b in (0..=degree - a).rev() {
                terms.push([a, b, degree - a - b]);
            }
        }
    }
    terms
}

/// The position of `n` in [`multi_indices`] (of any order ≥ |n|): the terms of lower degree
/// come first, then within degree d = |n| the (n_x, n_y) in descending order.
pub fn term_position(n: [usize; 3]) -> usize {
    let degree = n[0] + n[1] + n[2];
    let below = degree * (degree + 1) * (degree + 2) / 6;
    // within the degree: a from degree down to n_x, each a contributing (degree − a + 1) terms
    let before_a: usize = (n[0] + 1..=degree).map(|a| degree - a + 1).sum();
    below + before_a + (degree - n[0] - n[1])
}
