//! Tasks and objects: the eight everyday imitation tasks (one file each, registered in one list)
//! and the seven target-reaching objects, with their scenes, demos and success checks.

pub mod reach;
