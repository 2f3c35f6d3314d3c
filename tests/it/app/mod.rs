//! The application layer (`uuvlmi::app`) against the modules it calls and the binary.

mod contradictions;
mod layer;
