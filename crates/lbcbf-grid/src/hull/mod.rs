//! The upper convex hull of the lifted grid points: the exact argmax of
//! `max_q h_q(x)` by a walk on the hull.
//!
//! With `g_k(z) = c_k + q_k . z` (the part of `h_q(x)` that depends on `q`,
//! see `argmax.rs`), `max_k g_k(z)` is the maximum of the linear function
//! `(i, j, c) -> c + i zx + j zy` over the lifted points; it is attained at
//! a vertex of their **upper** convex hull (the faces whose outward normal
//! points up), and steepest ascent along the hull's edges finds it
//! (`walk.rs`). Ties (`S`, paper footnote 2): the smallest grid index wins.
//!
//! | file | concept |
//! |---|---|
//! | `predicates.rs` | exact orientation tests |
//! | `flip/` | the mesh over every grid point: triangulate, flip, repair |
//! | `quickhull.rs` | Quickhull's vertex graph over the kept points |
//! | `walk.rs` | the one steepest-ascent walk both are searched with |
//! | `index.rs` | which of the two a margin map holds |

mod flip;
mod index;
mod predicates;
mod quickhull;
mod walk;

pub(crate) use index::HullIndex;
pub use index::HullKind;
