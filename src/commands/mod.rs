//! What the command line runs, each on top of [`run::run`] (preset → scene → solver →
//! observers): one run with the outputs it asks for ([`execute`]), a watch session
//! ([`watch`]), all sixteen schemes ([`run_all`]), the accuracy–cost study ([`study`]) and the
//! seed's schemes over many random structures with their statistics ([`reproduce`]); many runs share
//! the cores through [`batch`].

pub mod batch;
pub mod execute;
pub mod reproduce;
pub mod run;
pub mod run_all;
pub mod study;
pub mod watch;
