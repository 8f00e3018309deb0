//! The regular icosahedron, the seed of every geodesic sphere in the project (the
//! benchmark scale series and the backend test scene).

/// The 12 vertices (not normalised: `(0, ±1, ±φ)` and its cyclic permutations).
pub const VERTICES: [[f64; 3]; 12] = {
    const P: f64 = 1.618_033_988_749_895; // (1 + √5) / 2
    [
        [-1.0, P, 0.0],
        [1.0, P, 0.0],
        [-1.0, -P, 0.0],
        [1.0, -P, 0.0],
        [0.0, -1.0, P],
        [0.0, 1.0, P],
        [0.0, -1.0, -P],
        [0.0, 1.0, -P],
        [P, 0.0, -1.0],
        [P, 0.0, 1.0],
        [-P, 0.0, -1.0],
        [-P, 0.0, 1.0],
    ]
};

/// The 20 faces, wound counter-clockwise seen from outside.
pub const FACES: [[u32; 3]; 20] = [
    [0, 11, 5],
    [0, 5, 1],
    [0, 1, 7],
    [0, 7, 10],
    [0, 10, 11],
    [1, 5, 9],
    [5, 11, 4],
    [11, 10, 2],
    [10, 7, 6],
    [7, 1, 8],
    [3, 9, 4],
    [3, 4, 2],
    [3, 2, 6],
    [3, 6, 8],
    [3, 8, 9],
    [4, 9, 5],
    [2, 4, 11],
    [6, 2, 10],
    [8, 6, 7],
    [9, 8, 1],
];
