//! Prints what the runner reads from the step shader: its bindings and the fixed loop
//! iterations of one step (`cargo run -p quadcpg-kernels --example shader_facts`).
fn main() {
    let f = kernels::reflect::shader_facts(&kernels::shader_source(), kernels::ENTRY_POINT)
        .expect("the shader's facts");
    for b in &f.bindings {
        println!("binding {} {} {:?}", b.binding, b.name, b.kind);
    }
    println!(
        "fixed loop iterations per step: {}",
        f.fixed_loop_iterations_per_step
    );
    println!("data-dependent loops in: {:?}", f.data_dependent);
}
