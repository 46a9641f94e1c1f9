//! Bundle adjustment in the Large (BAL) problems: the Snavely camera with its reprojection
//! factor, and the text files of the BAL dataset.

mod camera;
mod file;

pub use camera::{BalCamera, BalReprojection};
pub use file::{BalKeys, BalObservation, BalProblem};
