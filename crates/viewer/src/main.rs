//! `mrpnn-viewer`: real-time MRPNN in a window, with live sliders and the reference path tracer
//! one key (R) away. (In a page the viewer starts from `crates/web` instead.)

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    use clap::Parser;
    let args = mrpnn_viewer::Args::parse();
    match mrpnn_viewer::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(target_arch = "wasm32")]
fn main() {}
