//! `axode_node`: the ROS 2 node (see `axode::node`).
fn main() {
    std::process::exit(axode::node::main_with_args(std::env::args().collect()));
}
