//! One module per subcommand; each exposes clap `Args` and `run(args, ctx)`.
pub mod contact;
pub mod homotopy;
pub mod mesh;
pub mod pickup;
pub mod rest_shape;
pub mod rigid;
pub mod squeeze2d;
pub mod static_solve;
pub mod study;
