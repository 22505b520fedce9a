//! The text syntax for people: a lexer, a recursive-descent parser that
//! records node spans under JSON pointers, and the canonical pretty
//! printer. `parse(print(s)) == s` for every schedule whose identifiers are
//! valid (property-tested).

pub mod lexer;
pub mod parser;
pub mod printer;

pub use parser::{MAX_PARSE_DEPTH, parse};
pub use printer::print;
