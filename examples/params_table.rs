//! Prints the parameter table of the README (`cargo run --example params_table`, or `tests/update_readme_table.sh`).
fn main() {
    print!("{}", ins_gps_sim::config::params::markdown_table_compact());
}
