//! Picking the burn device at run time: a GPU through wgpu when one exists, else the CPU.

use burn::tensor::{Device, DeviceKind};

#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum DeviceChoice {
    /// A GPU adapter through wgpu if there is one, else the CPU.
    Auto,
    /// wgpu on the best adapter it finds (a software one such as lavapipe included).
    Wgpu,
    /// burn's Flex CPU backend.
    Cpu,
}

impl DeviceChoice {
    /// As the command line spells it (`--device NAME`).
    pub fn name(self) -> &'static str {
        match self {
            DeviceChoice::Auto => "auto",
            DeviceChoice::Wgpu => "wgpu",
            DeviceChoice::Cpu => "cpu",
        }
    }
}

/// The device and a line saying what it is.
pub fn select(choice: DeviceChoice) -> anyhow::Result<(Device, String)> {
    match choice {
        DeviceChoice::Cpu => Ok(cpu("--device cpu")),
        DeviceChoice::Wgpu => wgpu(DeviceKind::DefaultDevice)
            .map_err(|e| anyhow::anyhow!("--device wgpu: no wgpu adapter could be opened: {e}")),
        DeviceChoice::Auto => {
            for kind in [
                DeviceKind::DiscreteGpu(0),
                DeviceKind::IntegratedGpu(0),
                DeviceKind::VirtualGpu(0),
            ] {
                if let Ok(found) = wgpu(kind) {
                    return Ok(found);
                }
            }
            // A CPU adapter (lavapipe) is not taken: Flex trains ~8x faster on the CPU.
            Ok(cpu("no GPU adapter found through wgpu"))
        }
    }
}

fn cpu(why: &str) -> (Device, String) {
    (Device::flex(), format!("device: CPU (burn Flex) [{why}]"))
}

fn wgpu(kind: DeviceKind) -> Result<(Device, String), String> {
    // Adapter discovery can panic inside the driver stack; treat that as "none".
    let init = std::panic::catch_unwind(|| Device::wgpu_options().device_kind(kind.clone()).init());
    match init {
        Ok(Ok(device)) => {
            let line = format!("device: wgpu adapter ({kind:?}) {device:?}");
            Ok((device, line))
        }
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("adapter initialisation panicked".to_string()),
    }
}
