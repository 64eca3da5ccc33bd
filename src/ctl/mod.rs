//! `rig-sim ctl INSTANCE ...`: run-time control over iceoryx2 request-response on
//! `rig-sim/<instance>/control`. The daemon's control thread parses each request (the words
//! of [`crate::scenario::words`]), hands the action to the real-time loop through
//! [`link::CtlLink`], and answers with what the loop did.

pub mod client;
pub mod link;
pub mod payload;
pub mod server;
pub mod text;

use crate::ipc as services;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::request_response::PortFactory;
use payload::{ControlRequest, ControlResponse};

pub type ControlService = PortFactory<ipc::Service, ControlRequest, (), ControlResponse, ()>;

/// The control service of `instance`; `create` on the daemon's side, open only on the
/// client's (so a client of an instance that is not running gets a clear error).
pub fn control_service(
    node: &Node<ipc::Service>,
    instance: &str,
    create: bool,
) -> anyhow::Result<ControlService> {
    control_service_of(node, instance, create)
}

/// [`control_service`] on a node of another service variant ([`services::node_of`]).
pub fn control_service_of<S: iceoryx2::service::Service>(
    node: &Node<S>,
    instance: &str,
    create: bool,
) -> anyhow::Result<PortFactory<S, ControlRequest, (), ControlResponse, ()>> {
    let builder = node
        .service_builder(&services::name(instance, "control")?)
        .request_response::<ControlRequest, ControlResponse>();
    let full = services::service_name(instance, "control");
    if create {
        builder
            // Every kit Rig, librigsim handle, monitor and rig-probe holds one while open.
            .max_clients(64)
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("iceoryx2 service {full}: {e:?}"))
    } else {
        builder.open().map_err(|e| match e {
            iceoryx2::service::builder::request_response::RequestResponseOpenError::DoesNotExist => {
                anyhow::anyhow!(
                    "no rig-sim daemon with instance `{instance}` is running (no iceoryx2 service {full})"
                )
            }
            e => anyhow::anyhow!("iceoryx2 service {full}: {e:?}"),
        })
    }
}
