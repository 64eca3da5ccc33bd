//! `rig-probe send`: one command to the daemon, over iceoryx2 (default) or CAN.

use iceoryx2::port::update_connections::UpdateConnections;
use rig_sim::can::frames::command;
use rig_sim::ipc::{self, CommandMessage};
use rig_sim::rig::{Command, Rotor};
use socketcan::{CanFrame, CanSocket, EmbeddedFrame, Socket, StandardId};

#[derive(clap::Args, Debug)]
pub struct SendArgs {
    /// The daemon's iceoryx2 instance.
    #[arg(long, default_value = "default")]
    instance: String,
    /// Send as a CAN frame on IFACE instead of over iceoryx2.
    #[arg(long, value_name = "IFACE")]
    can: Option<String>,
    /// The rolling counter of the CAN frame (0-15).
    #[arg(long, default_value = "1", value_parser = clap::value_parser!(u8).range(0..=15))]
    counter: u8,
    /// iceoryx2: how long to stay after sending, so the daemon reads the command, ms.
    #[arg(long, default_value_t = ipc::PUBLISHER_LINGER.as_millis() as u64)]
    linger_ms: u64,
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand, Debug)]
enum What {
    /// Roller speed setpoint, m/s.
    Speed { speed_m_s: f64 },
    /// Clamp the gimbal (over iceoryx2 the rotor keeps its mode; GIMBAL_CMD always carries
    /// one, passive here).
    Lock,
    /// Release the gimbal, rotor passive through the gear.
    Free,
    /// Release the gimbal, rotor driven at RAD_S.
    Driven {
        #[arg(allow_negative_numbers = true)]
        rotor_rad_s: f64,
    },
    /// Kick: lateral Y (m) and yaw PSI (rad).
    Kick {
        #[arg(allow_negative_numbers = true)]
        y_m: f64,
        #[arg(allow_negative_numbers = true, default_value = "0")]
        psi_rad: f64,
    },
    /// Wheelset to rest, roller stopped.
    Reset,
}

pub fn run(a: &SendArgs) -> anyhow::Result<u8> {
    let c = match a.what {
        What::Speed { speed_m_s } => Command::SetSpeed { speed_m_s },
        // Over iceoryx2 the clamp leaves the rotor as it is; GIMBAL_CMD always carries a
        // mode, passive here.
        What::Lock => Command::Gimbal {
            locked: true,
            rotor: None,
        },
        What::Free => Command::Gimbal {
            locked: false,
            rotor: Some(Rotor::Passive),
        },
        What::Driven { rotor_rad_s } => Command::Gimbal {
            locked: false,
            rotor: Some(Rotor::Driven { rotor_rad_s }),
        },
        What::Kick { y_m, psi_rad } => Command::Kick { y_m, psi_rad },
        What::Reset => Command::Reset,
    };
    match &a.can {
        Some(iface) => {
            let f = command::encode(&c, a.counter);
            let socket = CanSocket::open(iface).map_err(|e| {
                anyhow::anyhow!("{}", rig_sim::can::io::explain_open_error(iface, &e))
            })?;
            let id = StandardId::new(f.id).expect("command IDs are standard");
            let frame = CanFrame::new(id, &f.data).expect("8 bytes fit");
            socket.write_frame(&frame)?;
            eprintln!(
                "rig-probe: sent {c:?} as 0x{:03X}#{} on {iface}",
                f.id,
                hex(&f.data)
            );
        }
        None => {
            let node = ipc::node(&format!("rig-probe-{}", std::process::id()))?;
            let publisher = ipc::command_publisher(&node, &a.instance)?;
            // Connect to the daemon's subscriber before sending, and stay until it has read the
            // command: iceoryx2 takes back what a publisher sent when the publisher goes away.
            publisher
                .update_connections()
                .map_err(|e| anyhow::anyhow!("connecting to the daemon: {e:?}"))?;
            publisher
                .send_copy(CommandMessage::from_command(&c))
                .map_err(|e| anyhow::anyhow!("sending the command: {e:?}"))?;
            eprintln!(
                "rig-probe: sent {c:?} on {}",
                ipc::service_name(&a.instance, "command")
            );
            std::thread::sleep(std::time::Duration::from_millis(a.linger_ms));
        }
    }
    Ok(0)
}

fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02X}")).collect()
}
