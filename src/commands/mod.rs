//! What the command line runs, each on top of [`run::run`] (preset → scene → solver →
//! observers): one run with the outputs it asks for ([`execute`]), a watch session
//! ([`watch`]), all sixteen schemes ([`run_all`]) and the accuracy–cost study ([`study`]).

pub mod execute;
pub mod run;
pub mod run_all;
pub mod study;
pub mod watch;
