//! Joining a run: the per-run config, cleanup of an earlier crashed run, this side's node,
//! the run's services and the receiving ports.

use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe as pubsub_factory};

use super::error::taken_hint;
use super::naming::{node_name, ServiceNames};
use super::{cleanup_run, init_logging, Endpoint, Options, Ports, RunNames, TransportError};
use crate::failure::{retry, Failure};
use crate::protocol::{encode_run_id, Hello, Participant, StepHeader};

/// The run's six services as this side sees them (out: it sends, in: it receives).
struct Services<S: iceoryx2::service::Service> {
    data_out: pubsub_factory::PortFactory<S, [f64], StepHeader>,
    data_in: pubsub_factory::PortFactory<S, [f64], StepHeader>,
    hello_out: pubsub_factory::PortFactory<S, [u32], Hello>,
    hello_in: pubsub_factory::PortFactory<S, [u32], Hello>,
    event_out: event_factory::PortFactory<S>,
    event_in: event_factory::PortFactory<S>,
}

/// How `open` names its errors: the run and this side.
#[derive(Clone, Copy)]
struct Joining<'a> {
    run_id: &'a str,
    role: Participant,
}

impl Joining<'_> {
    fn ipc(&self, what: &str, e: &dyn std::fmt::Debug) -> TransportError {
        TransportError::Ipc { run_id: self.run_id.to_string(), role: self.role, what: what.to_string(), detail: format!("{e:?}") }
    }

    /// A service that cannot be opened: full means the run already has both participants.
    fn service_error(&self, name: &str, e: &dyn Failure) -> TransportError {
        if e.is_full() {
            TransportError::Handshake {
                run_id: self.run_id.to_string(),
                role: self.role,
                detail: format!("cannot open service `{name}`: the run already has its two participants"),
            }
        } else {
            self.ipc(&format!("opening service `{name}`"), e)
        }
    }

    /// A port that cannot be created (a port limit hit names the likely cause).
    fn port_error(&self, what: &str, e: &dyn Failure) -> TransportError {
        TransportError::Handshake {
            run_id: self.run_id.to_string(),
            role: self.role,
            detail: format!("cannot create the {what} ({e:?}){}", taken_hint(e, self.role)),
        }
    }
}

/// Removes the resources of dead nodes of the run (an earlier crash with the same run id);
/// returns how many were cleaned and the ids of all dead nodes seen. Until the peer's hello
/// names its node, a dead node with the peer's name is this run's peer only if it was not
/// there already.
fn clean_stale_nodes<S: iceoryx2::service::Service>(config: &Config) -> (u64, Vec<u128>) {
    let mut cleaned = 0u64;
    let mut ids = Vec::new();
    let _ = Node::<S>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            ids.push(view.id().value());
            if view.try_remove_stale_resources().is_ok() {
                cleaned += 1;
            }
        }
        CallbackProgression::Continue
    });
    (cleaned, ids)
}

/// A publish–subscribe service of the lockstep: two nodes, one publisher, one subscriber,
/// no history, no overflow (a lost sample is an error, never a silent overwrite).
fn lockstep_service<S, Element, Header>(
    node: &Node<S>,
    name: &ServiceName,
    borrowed_samples: usize,
    deadline: Instant,
    poll: Duration,
) -> Result<pubsub_factory::PortFactory<S, [Element], Header>, PublishSubscribeOpenOrCreateError>
where
    S: iceoryx2::service::Service,
    Element: std::fmt::Debug + ZeroCopySend + 'static,
    Header: std::fmt::Debug + ZeroCopySend + 'static,
{
    retry(deadline, poll, || {
        node.service_builder(name)
            .publish_subscribe::<[Element]>()
            .user_header::<Header>()
            .enable_safe_overflow(false)
            .subscriber_max_buffer_size(2)
            .subscriber_max_borrowed_samples(borrowed_samples)
            .history_size(0)
            .max_publishers(1)
            .max_subscribers(1)
            .max_nodes(2)
            .open_or_create()
    })
}

impl<S: iceoryx2::service::Service> Services<S> {
    /// Opens (or creates) the run's services; the peer may be doing the same at once, so
    /// each is retried until `options.connect_timeout` (at most 5 s).
    fn open(node: &Node<S>, names: &RunNames, who: Joining, options: &Options) -> Result<Self, TransportError> {
        let sn = ServiceNames::new(names, who.role);
        let deadline = Instant::now() + options.connect_timeout.min(Duration::from_secs(5));
        let poll = options.join_poll_interval;
        let service_name = |s: &str| ServiceName::new(s).map_err(|e| who.ipc(&format!("service name `{s}`"), &e));
        let data = |name: &str| lockstep_service(node, &service_name(name)?, 2, deadline, poll).map_err(|e| who.service_error(name, &e));
        let hello = |name: &str| lockstep_service(node, &service_name(name)?, 1, deadline, poll).map_err(|e| who.service_error(name, &e));
        let event = |name: &str| {
            let n = service_name(name)?;
            retry(deadline, poll, || node.service_builder(&n).event().max_notifiers(1).max_listeners(1).max_nodes(2).open_or_create())
                .map_err(|e| who.service_error(name, &e))
        };
        Ok(Services {
            data_out: data(&sn.data_out)?,
            data_in: data(&sn.data_in)?,
            hello_out: hello(&sn.hello_out)?,
            hello_in: hello(&sn.hello_in)?,
            event_out: event(&sn.event_out)?,
            event_in: event(&sn.event_in)?,
        })
    }

    /// The receiving ports (listener, then subscribers: see the handshake's ordering
    /// argument) and the notifier; the sending publishers come with the handshake.
    fn ports(self, who: Joining) -> Result<Ports<S>, TransportError> {
        let listener = self.event_in.listener_builder().create().map_err(|e| who.port_error("event listener", &e))?;
        let data_sub = self.data_in.subscriber_builder().buffer_size(2).create().map_err(|e| who.port_error("step subscriber", &e))?;
        let hello_sub = self.hello_in.subscriber_builder().buffer_size(2).create().map_err(|e| who.port_error("hello subscriber", &e))?;
        let notifier = self.event_out.notifier_builder().create().map_err(|e| who.port_error("event notifier", &e))?;
        Ok(Ports {
            data_pub: None,
            hello_pub: None,
            data_sub,
            hello_sub,
            notifier,
            listener,
            _data_out: self.data_out,
            _data_in: self.data_in,
            hello_out: self.hello_out,
            _hello_in: self.hello_in,
            _event_out: self.event_out,
            _event_in: self.event_in,
        })
    }
}

impl<S: iceoryx2::service::Service> Endpoint<S> {
    /// Joins run `run_id` as `role`: per-run config, cleanup of an earlier crashed run's
    /// resources, this side's node, the run's services and every receiving port. Fails if
    /// the run id is invalid or another participant already holds this role in the run.
    pub fn open(run_id: &str, role: Participant, options: Options) -> Result<Endpoint<S>, TransportError> {
        if role == Participant::Recorder {
            return Err(TransportError::Usage {
                run_id: run_id.to_string(),
                role,
                detail: "the recorder takes no part in the coupling lockstep (it reads frames: ipc::frames)".into(),
            });
        }
        init_logging();
        let names = RunNames::new(run_id, &options.root_base)?;
        let config = names.config()?;
        let result = Self::open_with(names.clone(), config.clone(), role, options);
        if result.is_err() {
            // Whatever this attempt created is dropped by now; leave nothing behind.
            cleanup_run::<S>(&config, &names);
        }
        result
    }

    fn open_with(names: RunNames, config: Config, role: Participant, options: Options) -> Result<Endpoint<S>, TransportError> {
        let who = Joining { run_id: &names.run_id, role };
        let (stale_nodes_cleaned, stale_ids) = clean_stale_nodes::<S>(&config);
        let node_name = NodeName::new(&node_name(role)).map_err(|e| who.ipc("node name", &e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| who.ipc("creating the node", &e))?;
        let ports = Services::open(&node, &names, who, &options)?.ports(who)?;
        Ok(Endpoint {
            run_id_bytes: encode_run_id(&names.run_id),
            names,
            role,
            options,
            config,
            ports: Some(ports),
            node: Some(node),
            peer: None,
            peer_seen: false,
            agreement: None,
            last_sent: None,
            last_received: None,
            stale_nodes_cleaned,
            stale_ids,
        })
    }
}
