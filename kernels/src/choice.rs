//! Which backend runs a job: the CLI's `--backend` and Python's `backend=`, one rule for both.
//! `cpu` is the rayon CPU backend (the reference), `gpu` the WGSL backend on any adapter, and
//! `auto` a hardware GPU when there is one, else the CPU (a software adapter such as Mesa's
//! lavapipe is slower than the CPU backend, so `auto` does not take it).

use engine::{Backend, BackendError, CpuBackend, LaneWidth};

use crate::GpuBackend;

/// `cpu`, `gpu` or `auto`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// The rayon CPU backend.
    Cpu,
    /// The WGSL/wgpu GPU backend (any adapter, software ones included).
    Gpu,
    /// A hardware GPU when one exists, else the CPU.
    Auto,
}

impl BackendChoice {
    /// The names, in the order the help lists them.
    pub const NAMES: [&'static str; 3] = ["cpu", "gpu", "auto"];

    /// `cpu`, `gpu` or `auto`; else what was wrong, in one line.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "cpu" => Ok(Self::Cpu),
            "gpu" => Ok(Self::Gpu),
            "auto" => Ok(Self::Auto),
            _ => Err(format!(
                "unknown backend {text:?}; expected one of cpu, gpu, auto"
            )),
        }
    }
}

/// Why a backend could not be started.
#[derive(Debug)]
pub enum StartError {
    /// `gpu` was asked for and no adapter exists: the caller's setup, not a bug (why, in one
    /// line: usually no Vulkan driver).
    NoAdapter(String),
    /// The device or the thread pool failed to start.
    Device(BackendError),
}

impl StartError {
    /// One line for a user who asked for `what` (`--backend gpu`, `backend='gpu'`).
    pub fn message(&self, what: &str) -> String {
        match self {
            StartError::NoAdapter(why) => format!(
                "{what}: no GPU adapter found: {why} (a GPU needs its Vulkan, Metal or DX12 driver; without a GPU, Mesa's lavapipe, Debian's mesa-vulkan-drivers, is one)"
            ),
            StartError::Device(e) => format!("{what}: {e}"),
        }
    }
}

/// A started backend: the device, how many CPU threads it uses, and what `auto` chose and why
/// (None when it ran what was asked for).
pub struct Started {
    /// The backend.
    pub backend: Box<dyn Backend + Send + Sync>,
    /// CPU threads it uses (1 for the GPU: one host thread drives it).
    pub threads: usize,
    /// One line on `auto`'s fallback to the CPU, for the caller to show.
    pub note: Option<String>,
}

/// Checks that `choice` can start without starting it: `gpu` needs an adapter; `cpu` and
/// `auto` always pass.
pub fn check(choice: BackendChoice) -> Result<(), StartError> {
    match choice {
        BackendChoice::Gpu => crate::probe_adapter()
            .map(|_| ())
            .map_err(|why| StartError::NoAdapter(one_line(&why))),
        BackendChoice::Cpu | BackendChoice::Auto => Ok(()),
    }
}

/// Starts `choice`: the GPU on the first adapter wgpu finds, or the CPU backend on `threads`
/// threads (default: all cores) stepping `lanes` instances side by side.
pub fn start(
    choice: BackendChoice,
    threads: Option<usize>,
    lanes: LaneWidth,
) -> Result<Started, StartError> {
    check(choice)?;
    let mut note = None;
    if choice != BackendChoice::Cpu {
        match GpuBackend::new() {
            Ok(gpu) if choice == BackendChoice::Auto && gpu.is_software() => {
                note = Some(format!(
                    "--backend auto: the only GPU adapter is a software one ({}), so this runs on the CPU; --backend gpu uses it anyway",
                    gpu.adapter()
                ));
            }
            Ok(gpu) => {
                return Ok(Started {
                    backend: Box::new(gpu),
                    threads: 1,
                    note: None,
                });
            }
            Err(BackendError::Unavailable(_, why)) if choice == BackendChoice::Gpu => {
                return Err(StartError::NoAdapter(one_line(&why)));
            }
            Err(e) if choice == BackendChoice::Gpu => return Err(StartError::Device(e)),
            Err(e) => {
                let why = match e {
                    BackendError::Unavailable(_, why) => why,
                    e => e.to_string(),
                };
                note = Some(format!(
                    "--backend auto: no usable GPU ({}), so this runs on the CPU",
                    one_line(&why)
                ));
            }
        }
    }
    let (cpu, threads) = start_cpu(threads, lanes).map_err(StartError::Device)?;
    Ok(Started {
        backend: Box::new(cpu),
        threads,
        note,
    })
}

/// The CPU backend on `threads` threads (default: all cores) stepping `lanes` instances side by
/// side, with its thread count.
pub fn start_cpu(
    threads: Option<usize>,
    lanes: LaneWidth,
) -> Result<(CpuBackend, usize), BackendError> {
    let backend = match threads {
        Some(n) => CpuBackend::with_threads(n)?,
        None => CpuBackend::new(),
    };
    let threads = threads.unwrap_or_else(rayon::current_num_threads);
    Ok((backend.with_lanes(lanes), threads))
}

/// `text` on one line: a driver's multi-line complaint joined with "; ".
fn one_line(text: &str) -> String {
    text.split(['\n', '\r'])
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_names_parse_and_nothing_else_does() {
        for (name, want) in BackendChoice::NAMES.iter().zip([
            BackendChoice::Cpu,
            BackendChoice::Gpu,
            BackendChoice::Auto,
        ]) {
            assert_eq!(BackendChoice::parse(name), Ok(want));
        }
        let e = BackendChoice::parse("GPU\n").unwrap_err();
        assert!(
            e.contains("\"GPU\\n\"") && e.contains("cpu, gpu, auto"),
            "{e}"
        );
        assert!(!e.contains('\n'));
    }

    #[test]
    fn cpu_starts_on_the_threads_asked_for_and_says_nothing() {
        let s = start(BackendChoice::Cpu, Some(1), LaneWidth::auto()).unwrap();
        assert_eq!((s.threads, s.backend.name()), (1, "cpu"));
        assert!(s.note.is_none());
    }

    #[test]
    fn no_adapter_names_the_driver_to_install_in_one_line() {
        let m = StartError::NoAdapter("no adapter; at all".into()).message("backend='gpu'");
        assert!(m.starts_with("backend='gpu': no GPU adapter found: no adapter"));
        assert!(
            m.contains("mesa-vulkan-drivers") && !m.contains('\n'),
            "{m}"
        );
    }
}
