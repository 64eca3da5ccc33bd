//! `rig-probe send`: one command to the daemon, over iceoryx2 (default) or CAN.

use iceoryx2::port::update_connections::UpdateConnections;
use rig_sim::can::plan::firmware;
use rig_sim::can::plan::quantity::{Binding, Received};
use rig_sim::ipc::{self, CommandMessage};
use rig_sim::rig::{Command, Rotor};
use socketcan::{CanFdSocket, Socket};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct SendArgs {
    /// The daemon's iceoryx2 instance.
    #[arg(long, default_value = "default")]
    instance: String,
    /// Send as a CAN frame on IFACE instead of over iceoryx2.
    #[arg(long, value_name = "IFACE")]
    can: Option<String>,
    /// The rolling counter of the CAN frame (its low bits, as wide as the DBC's counter).
    #[arg(long, default_value = "1")]
    counter: u64,
    /// CAN: the daemon's config, whose DBC and mapping encode the frame (default: rig-sim's
    /// own config/rig.dbc).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// CAN: a value for another command quantity the same message carries, in SI units
    /// (`command.speed=1.5`); repeatable.
    #[arg(long = "with", value_name = "QUANTITY=VALUE")]
    with: Vec<String>,
    /// Print what would be sent (CAN: each frame in cansend's `ID#DATA` / `ID##FDATA` form,
    /// on stdout; iceoryx2: the command message's fields) and send nothing: no interface and
    /// no daemon needed.
    #[arg(long)]
    dry_run: bool,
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
            let config = rig_sim::config::RigConfig::load_or_default(a.config.as_deref())?;
            let compiled = rig_sim::can::plan::load::load(&config).map_err(anyhow::Error::msg)?;
            anyhow::ensure!(
                compiled.errors.is_empty(),
                "the CAN mapping has errors (see `rig-sim can check`): {}",
                compiled.errors.join("; ")
            );
            let with = a
                .with
                .iter()
                .map(|w| parse_with(w))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let frames =
                firmware::frames(&compiled.plan, &firmware::quantities(&c), &with, a.counter)
                    .map_err(anyhow::Error::msg)?;
            if a.dry_run {
                for f in &frames {
                    println!("{}", cansend_text(f));
                }
                return Ok(0);
            }
            let socket = CanFdSocket::open(iface).map_err(|e| {
                anyhow::anyhow!("{}", rig_sim::can::io::explain_open_error(iface, &e))
            })?;
            for f in frames {
                let frame = rig_sim::can::io::to_socket_frame(&f)
                    .ok_or_else(|| anyhow::anyhow!("frame {} cannot be built", f.id_text()))?;
                socket.write_frame(&frame)?;
                eprintln!("rig-probe: sent {c:?} as {} on {iface}", cansend_text(&f));
            }
        }
        None if a.dry_run => {
            let m = CommandMessage::from_command(&c);
            println!(
                "{} kind={} a={} b={}",
                ipc::service_name(&a.instance, "command"),
                m.kind,
                m.a,
                m.b
            );
        }
        None => {
            use rig_sim::ctl::client::{Counters, Session, Taken, taken};
            let wait = std::time::Duration::from_secs(5);
            let node = ipc::node(&format!("rig-probe-{}", std::process::id()))?;
            // Open, never create: with no daemon there is nobody to send to.
            let publisher = ipc::open_service::<CommandMessage>(&node, &a.instance, "command")?
                .publisher_builder()
                .create()
                .map_err(|e| anyhow::anyhow!("iceoryx2 command publisher: {e:?}"))?;
            let session = Session::open(&a.instance)?;
            let before = Counters::ask(&session, wait)?;
            // Connect to the daemon's subscriber before sending, and stay until it has read the
            // command: iceoryx2 takes back what a publisher sent when the publisher goes away.
            publisher
                .update_connections()
                .map_err(|e| anyhow::anyhow!("connecting to the daemon: {e:?}"))?;
            publisher
                .send_copy(CommandMessage::from_command(&c))
                .map_err(|e| anyhow::anyhow!("sending the command: {e:?}"))?;
            let service = ipc::service_name(&a.instance, "command");
            let verdict = taken(&session, before, wait);
            std::thread::sleep(std::time::Duration::from_millis(a.linger_ms));
            match verdict? {
                Taken::Applied { tick } => {
                    eprintln!("rig-probe: sent {c:?} on {service}: applied by tick {tick}");
                }
                Taken::Rejected { tick } => {
                    eprintln!(
                        "rig-probe: sent {c:?} on {service}: REJECTED by the daemon at tick {tick} (out of the command's range; see `rig-sim ctl {} status`)",
                        a.instance
                    );
                    return Ok(1);
                }
                Taken::Refused { tick } => {
                    eprintln!(
                        "rig-probe: sent {c:?} on {service}: REFUSED by the rig at tick {tick} (a kick beyond a stop, or the plant guard has tripped)",
                    );
                    return Ok(1);
                }
            }
        }
    }
    Ok(0)
}

/// `command.speed=1.5` -> the quantity and its value.
fn parse_with(w: &str) -> anyhow::Result<(Received, f64)> {
    let (name, value) = w
        .split_once('=')
        .ok_or_else(|| anyhow::anyhow!("--with {w}: expected QUANTITY=VALUE"))?;
    let Some(Binding::Received(q)) = Binding::parse(name) else {
        anyhow::bail!(
            "--with {w}: `{name}` is not a command quantity (command.speed, command.clamp, ...)"
        );
    };
    let v: f64 = value
        .parse()
        .map_err(|_| anyhow::anyhow!("--with {w}: `{value}` is not a number"))?;
    anyhow::ensure!(v.is_finite(), "--with {w}: must be finite");
    Ok((q, v))
}

/// A frame as cansend takes it: `ID#DATA`, CAN FD `ID##<flags>DATA` (flags 0).
fn cansend_text(f: &rig_sim::can::RawFrame) -> String {
    format!(
        "{}#{}{}",
        f.id_text(),
        if f.fd { "#0" } else { "" },
        hex(f.payload())
    )
}

fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02X}")).collect()
}
