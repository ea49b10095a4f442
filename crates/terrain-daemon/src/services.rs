//! The iceoryx2 side: nodes, the services with the limits of
//! [`ServiceLimits`], and small port bundles used by the daemon, `--replay
//! --publish`, client processes, tests and benchmarks.
//!
//! Policy (NOTES-ipc-mcap.md §2, §7):
//! - Nodes are built with `SignalHandlingMode::Disabled`; signal-hook owns
//!   SIGINT/SIGTERM, so iceoryx2 never swallows them.
//! - Every pub-sub service has safe overflow on and every publisher uses
//!   `DiscardData`: a slow, absent or dead subscriber loses its oldest
//!   samples, a publisher never blocks (`RetryUntilDelivered` can hang, #314).
//! - Each pub-sub service has a companion event service; publishers notify
//!   after each send (non-blocking datagram), listeners wait on it.
//! - The estimate service carries the model id and class names as
//!   attributes ([`terrain_msgs::ATTRIBUTE_MODEL_ID`],
//!   [`terrain_msgs::ATTRIBUTE_CLASS_NAMES`]) and keeps
//!   [`ServiceLimits::estimate_history`] estimates for late joiners.

use iceoryx2::node::{Node, NodeBuilder};
use iceoryx2::port::backpressure_strategy::BackpressureStrategy;
use iceoryx2::port::event_id::EventId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{NodeName, SemanticString, ServiceName, SignalHandlingMode, ZeroCopySend};
use iceoryx2::service::attribute::{
    AttributeKey, AttributeSpecifier, AttributeValue, AttributeVerifier,
};
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeCreateError;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use terrain_msgs::{
    ATTRIBUTE_CLASS_NAMES, ATTRIBUTE_MODEL_ID, ImuSample, NEW_DATA_EVENT_ID, Status,
    TerrainEstimate, WheelState,
};

use crate::config::{ServiceLimits, ServiceNames, WheelConfig};
use crate::error::Error;

/// The iceoryx2 service type of every terrain service (inter-process).
pub type Ipc = iceoryx2::service::ipc::Service;

/// Largest iceoryx2 attribute value, bytes (class names are joined into one).
pub const MAX_ATTRIBUTE_BYTES: usize = iceoryx2::constants::MAX_ATTRIBUTE_VALUE_LENGTH;

// The model rule (terrain_filter::model::check_class_names) promises that any
// valid model's names fit one attribute value; a new iceoryx2 with another
// limit must fail to build rather than refuse models at start-up.
const _: () = assert!(terrain_filter::model::MAX_CLASS_NAMES_BYTES == MAX_ATTRIBUTE_BYTES);

fn service_name(name: &str) -> Result<ServiceName, Error> {
    ServiceName::new(name).map_err(|e| Error::ipc("parse service name", name, e))
}

/// A node named `name` whose iceoryx2 signal handling is disabled.
pub fn node(name: &str) -> Result<Node<Ipc>, Error> {
    let node_name = NodeName::new(name).map_err(|e| Error::ipc("parse node name", name, e))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| Error::ipc("create node", name, e))
}

/// Removes the resources of dead iceoryx2 nodes (crashed processes); returns
/// (cleaned, failed).
pub fn cleanup_dead_nodes(node: &Node<Ipc>) -> (u64, u64) {
    let s = node.try_cleanup_dead_nodes();
    (s.cleanups, s.failed_cleanups)
}

/// The IMU service, opened or created with `limits`.
pub fn imu_service(
    node: &Node<Ipc>,
    name: &str,
    limits: &ServiceLimits,
) -> Result<PubSubFactory<Ipc, ImuSample, ()>, Error> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<ImuSample>()
        .max_publishers(limits.imu_max_publishers)
        .max_subscribers(limits.imu_max_subscribers)
        .subscriber_max_buffer_size(limits.imu_buffer)
        .subscriber_max_borrowed_samples(2)
        .history_size(0)
        .enable_safe_overflow(true)
        .max_nodes(limits.max_nodes)
        .open_or_create()
        .map_err(|e| Error::ipc("open or create service", name, e))
}

/// The wheel service, opened or created with the limits of `wheel` (buffer,
/// publishers) and `limits` (subscribers, nodes). Like the IMU service: safe
/// overflow, no history.
pub fn wheel_service(
    node: &Node<Ipc>,
    name: &str,
    wheel: &WheelConfig,
    limits: &ServiceLimits,
) -> Result<PubSubFactory<Ipc, WheelState, ()>, Error> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<WheelState>()
        .max_publishers(wheel.max_publishers)
        .max_subscribers(limits.imu_max_subscribers)
        .subscriber_max_buffer_size(wheel.buffer)
        .subscriber_max_borrowed_samples(2)
        .history_size(0)
        .enable_safe_overflow(true)
        .max_nodes(limits.max_nodes)
        .open_or_create()
        .map_err(|e| Error::ipc("open or create service", name, e))
}

/// An event service (the companion of a pub-sub service).
pub fn event_service(
    node: &Node<Ipc>,
    name: &str,
    limits: &ServiceLimits,
) -> Result<EventFactory<Ipc>, Error> {
    let n = limits.max_subscribers.max(limits.imu_max_publishers);
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(n)
        .max_listeners(n)
        .max_nodes(limits.max_nodes)
        .open_or_create()
        .map_err(|e| Error::ipc("open or create event service", name, e))
}

/// What the estimate service says about its model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelAttributes {
    /// Model id.
    pub model_id: u64,
    /// Class names, in class-index order.
    pub class_names: Vec<String>,
}

impl ModelAttributes {
    fn values(&self, name: &str) -> Result<[(AttributeKey, AttributeValue); 2], Error> {
        let joined = self.class_names.join(",");
        if joined.len() > MAX_ATTRIBUTE_BYTES || self.class_names.iter().any(|n| n.contains(',')) {
            return Err(Error::Ipc {
                op: "define attribute",
                name: name.to_string(),
                detail: format!(
                    "class names {joined:?} must contain no comma and join to at most {MAX_ATTRIBUTE_BYTES} bytes"
                ),
            });
        }
        let key = |k: &str| {
            AttributeKey::new(k.as_bytes()).map_err(|e| Error::ipc("attribute key", k, e))
        };
        let value = |v: &str| {
            AttributeValue::new(v.as_bytes()).map_err(|e| Error::ipc("attribute value", v, e))
        };
        Ok([
            (
                key(ATTRIBUTE_MODEL_ID)?,
                value(&format!("{:016x}", self.model_id))?,
            ),
            (key(ATTRIBUTE_CLASS_NAMES)?, value(&joined)?),
        ])
    }

    /// Reads the attributes of an estimate service.
    pub fn of(service: &PubSubFactory<Ipc, TerrainEstimate, ()>) -> Option<Self> {
        let set = service.attributes();
        let get = |k: &str| {
            let key = AttributeKey::new(k.as_bytes()).ok()?;
            set.key_value(&key, 0).map(|v| v.to_string())
        };
        let model_id = u64::from_str_radix(&get(ATTRIBUTE_MODEL_ID)?, 16).ok()?;
        let class_names = get(ATTRIBUTE_CLASS_NAMES)?
            .split(',')
            .map(str::to_string)
            .collect();
        Some(ModelAttributes {
            model_id,
            class_names,
        })
    }
}

/// Creates the estimate service with the model's attributes, or opens it if
/// it exists with the same attributes (an error names a different model).
pub fn estimate_service(
    node: &Node<Ipc>,
    name: &str,
    limits: &ServiceLimits,
    model: &ModelAttributes,
) -> Result<PubSubFactory<Ipc, TerrainEstimate, ()>, Error> {
    let [(k_id, v_id), (k_names, v_names)] = model.values(name)?;
    let attr = |e| Error::ipc("define attribute", name, e);
    let builder = || {
        Ok::<_, Error>(
            node.service_builder(&service_name(name)?)
                .publish_subscribe::<TerrainEstimate>()
                .max_publishers(2)
                .max_subscribers(limits.max_subscribers)
                .subscriber_max_buffer_size(limits.subscriber_buffer)
                .subscriber_max_borrowed_samples(2)
                .history_size(limits.estimate_history)
                .enable_safe_overflow(true)
                .max_nodes(limits.max_nodes),
        )
    };
    let spec = AttributeSpecifier::new()
        .define(&k_id, &v_id)
        .and_then(|s| s.define(&k_names, &v_names))
        .map_err(attr)?;
    match builder()?.create_with_attributes(&spec) {
        Ok(s) => Ok(s),
        Err(PublishSubscribeCreateError::AlreadyExists) => {
            let verifier = AttributeVerifier::new()
                .require(&k_id, &v_id)
                .and_then(|v| v.require(&k_names, &v_names))
                .map_err(attr)?;
            builder()?.open_with_attributes(&verifier).map_err(|e| Error::Ipc {
                op: "open existing estimate service",
                name: name.to_string(),
                detail: format!(
                    "{e:?} (it exists already; another daemon or another model owns it, or a client created it without the model attributes: start the daemon first)"
                ),
            })
        }
        Err(e) => Err(Error::ipc("create service", name, e)),
    }
}

/// The other live terraind nodes (`terraind-<pid>`, `terraind-replay-<pid>`)
/// attached to `service`, by node name; `own` is left out. Dead nodes are not
/// listed (the daemon cleans them at start).
pub fn other_daemons<T: std::fmt::Debug + ZeroCopySend + 'static>(
    service: &PubSubFactory<Ipc, T, ()>,
    own: &Node<Ipc>,
) -> Vec<String> {
    use iceoryx2::node::{NodeState, NodeView as _};
    let mut found = Vec::new();
    let own_id = *own.id();
    let _ = service.nodes(|state| {
        if let NodeState::Alive(view) = state
            && *view.id() != own_id
            && let Some(details) = view.details()
        {
            let name = details.name().to_string();
            if name.starts_with("terraind-") {
                found.push(name);
            }
        }
        iceoryx2::prelude::CallbackProgression::Continue
    });
    found.sort();
    found
}

/// Refuses to run beside another daemon on the same estimate service (two
/// daemons would each publish every estimate, so clients would get them
/// twice): called once this daemon's estimate publisher exists, so of two
/// daemons starting together at least one sees the other.
pub fn ensure_single_instance(
    service: &PubSubFactory<Ipc, TerrainEstimate, ()>,
    own: &Node<Ipc>,
    name: &str,
) -> Result<(), Error> {
    let publishers = service.dynamic_config().number_of_publishers();
    if publishers <= 1 {
        return Ok(());
    }
    let others = other_daemons(service, own);
    let who = if others.is_empty() {
        format!("{} other publisher(s)", publishers - 1)
    } else {
        others
            .iter()
            .map(|n| match n.rsplit('-').next() {
                Some(pid) if pid.bytes().all(|b| b.is_ascii_digit()) => {
                    format!("node {n} (pid {pid})")
                }
                _ => format!("node {n}"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    Err(Error::Ipc {
        op: "start on estimate service",
        name: name.to_string(),
        detail: format!(
            "another daemon already publishes on it: {who}; stop it, use other service names, or set [services] allow_second_instance = true"
        ),
    })
}

/// The status service, opened or created.
pub fn status_service(
    node: &Node<Ipc>,
    name: &str,
    limits: &ServiceLimits,
) -> Result<PubSubFactory<Ipc, Status, ()>, Error> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<Status>()
        .max_publishers(2)
        .max_subscribers(limits.max_subscribers)
        .subscriber_max_buffer_size(limits.subscriber_buffer)
        .subscriber_max_borrowed_samples(2)
        .history_size(1)
        .enable_safe_overflow(true)
        .max_nodes(limits.max_nodes)
        .open_or_create()
        .map_err(|e| Error::ipc("open or create service", name, e))
}

/// A publisher with its notifier: `publish` sends, then wakes listeners.
/// Never blocks: safe overflow on the service, `DiscardData` on the port,
/// non-blocking event datagrams.
pub struct NotifyingPublisher<T: std::fmt::Debug + ZeroCopySend + 'static> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    name: String,
}

impl<T: std::fmt::Debug + ZeroCopySend + Copy + 'static> NotifyingPublisher<T> {
    /// Ports on `service` and `event`.
    pub fn new(
        service: &PubSubFactory<Ipc, T, ()>,
        event: &EventFactory<Ipc>,
        name: &str,
    ) -> Result<Self, Error> {
        let publisher = service
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .max_loaned_samples(2)
            .create()
            .map_err(|e| Error::ipc("create publisher", name, e))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| Error::ipc("create notifier", name, e))?;
        Ok(Self {
            publisher,
            notifier,
            name: name.to_string(),
        })
    }

    /// Sends `value` and notifies; returns the number of subscribers reached.
    #[inline]
    pub fn publish(&self, value: T, notify: bool) -> Result<usize, Error> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| Error::ipc("loan", &self.name, e))?;
        let n = sample
            .write_payload(value)
            .send()
            .map_err(|e| Error::ipc("send", &self.name, e))?;
        if notify {
            self.notify()?;
        }
        Ok(n)
    }

    /// Wakes the listeners of the event service.
    #[inline]
    pub fn notify(&self) -> Result<(), Error> {
        self.notifier
            .notify_with_custom_event_id(EventId::new(NEW_DATA_EVENT_ID))
            .map(|_| ())
            .map_err(|e| Error::ipc("notify", &self.name, e))
    }

    /// Serves late joiners their history and connects new subscribers now.
    pub fn update_connections(&self) -> Result<(), Error> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| Error::ipc("update connections", &self.name, e))
    }
}

/// A subscriber with its listener.
pub struct ListeningSubscriber<T: std::fmt::Debug + ZeroCopySend + 'static> {
    subscriber: Subscriber<Ipc, T, ()>,
    listener: Listener<Ipc>,
    name: String,
}

impl<T: std::fmt::Debug + ZeroCopySend + Copy + 'static> ListeningSubscriber<T> {
    /// Ports on `service` and `event`, with a buffer of `buffer` samples.
    pub fn new(
        service: &PubSubFactory<Ipc, T, ()>,
        event: &EventFactory<Ipc>,
        name: &str,
        buffer: usize,
    ) -> Result<Self, Error> {
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| Error::ipc("create subscriber", name, e))?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(|e| Error::ipc("create listener", name, e))?;
        Ok(Self {
            subscriber,
            listener,
            name: name.to_string(),
        })
    }

    /// The next sample, copied out of shared memory.
    #[inline]
    pub fn try_receive(&self) -> Result<Option<T>, Error> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some(*s.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(Error::ipc("receive", &self.name, e)),
        }
    }

    /// Waits up to `timeout` for a notification (consuming all pending ones).
    pub fn wait(&self, timeout: std::time::Duration) -> Result<(), Error> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map(|_| ())
            .map_err(|e| Error::ipc("wait", &self.name, e))
    }

    /// Consumes pending notifications without waiting.
    pub fn drain_notifications(&self) -> Result<(), Error> {
        self.listener
            .try_wait(|_| {})
            .map(|_| ())
            .map_err(|e| Error::ipc("wait", &self.name, e))
    }

    /// The subscriber port.
    pub fn subscriber(&self) -> &Subscriber<Ipc, T, ()> {
        &self.subscriber
    }

    /// The listener port (for a WaitSet).
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }
}

/// Opens the IMU services for publishing, as an IMU process does.
pub fn imu_publisher(
    node: &Node<Ipc>,
    names: &ServiceNames,
    limits: &ServiceLimits,
) -> Result<NotifyingPublisher<ImuSample>, Error> {
    let service = imu_service(node, &names.imu, limits)?;
    let event = event_service(node, &names.imu_event, limits)?;
    NotifyingPublisher::new(&service, &event, &names.imu)
}

/// Opens the wheel services for publishing, as a robot's wheel process does.
pub fn wheel_publisher(
    node: &Node<Ipc>,
    names: &ServiceNames,
    wheel: &WheelConfig,
    limits: &ServiceLimits,
) -> Result<NotifyingPublisher<WheelState>, Error> {
    let service = wheel_service(node, &names.wheel, wheel, limits)?;
    let event = event_service(node, &names.wheel_event, limits)?;
    NotifyingPublisher::new(&service, &event, &names.wheel)
}

/// Opens an existing estimate service for subscribing, as a client does;
/// returns the subscriber and the model attributes. `buffer` must be at
/// most [`ServiceLimits::subscriber_buffer`] of the daemon.
pub fn estimate_subscriber(
    node: &Node<Ipc>,
    names: &ServiceNames,
    limits: &ServiceLimits,
    buffer: usize,
) -> Result<
    (
        ListeningSubscriber<TerrainEstimate>,
        Option<ModelAttributes>,
    ),
    Error,
> {
    let service = node
        .service_builder(&service_name(&names.estimate)?)
        .publish_subscribe::<TerrainEstimate>()
        .open()
        .map_err(|e| Error::ipc("open service", &names.estimate, e))?;
    let attributes = ModelAttributes::of(&service);
    let event = event_service(node, &names.estimate_event, limits)?;
    let sub = ListeningSubscriber::new(&service, &event, &names.estimate, buffer)?;
    Ok((sub, attributes))
}

/// Opens an existing status service for subscribing.
pub fn status_subscriber(
    node: &Node<Ipc>,
    names: &ServiceNames,
    limits: &ServiceLimits,
) -> Result<ListeningSubscriber<Status>, Error> {
    let service = node
        .service_builder(&service_name(&names.status)?)
        .publish_subscribe::<Status>()
        .open()
        .map_err(|e| Error::ipc("open service", &names.status, e))?;
    let event = event_service(node, &names.status_event, limits)?;
    ListeningSubscriber::new(&service, &event, &names.status, 4)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use terrain_filter::model::{MAX_CLASS_NAME_BYTES, check_class_names};

    /// The longest class list the model rule allows, in every allowed
    /// character, is published and read back through the real attribute
    /// (issue #15 row 14: a name the model took, iceoryx2 refused).
    #[test]
    fn the_longest_valid_class_list_is_published() {
        let alphabet: Vec<char> = ('a'..='z')
            .chain('A'..='Z')
            .chain('0'..='9')
            .chain(['_', '-', '.', ' '])
            .collect();
        let mut names: Vec<String> = (0..3)
            .map(|i| {
                let mut n: String = alphabet
                    .iter()
                    .cycle()
                    .skip(i * MAX_CLASS_NAME_BYTES)
                    .take(MAX_CLASS_NAME_BYTES)
                    .collect();
                // No space first or last.
                n.replace_range(..1, "x");
                n.replace_range(MAX_CLASS_NAME_BYTES - 1.., "y");
                n
            })
            .collect();
        // Fill the rest of the attribute: 3·64 + 3 commas + 61 = 256 bytes.
        names.push("z".repeat(MAX_ATTRIBUTE_BYTES - 3 * MAX_CLASS_NAME_BYTES - 3));
        assert_eq!(names.join(",").len(), MAX_ATTRIBUTE_BYTES);
        check_class_names(&names).unwrap();

        let node = node(&format!("terrain-test-attr-{}", std::process::id())).unwrap();
        let model = ModelAttributes {
            model_id: 0x0123_4567_89ab_cdef,
            class_names: names,
        };
        let name = format!("terrain-test/class-names/{}", std::process::id());
        let service = estimate_service(&node, &name, &ServiceLimits::default(), &model).unwrap();
        assert_eq!(ModelAttributes::of(&service), Some(model.clone()));

        // One byte more: the model rule refuses it, as does the daemon.
        let mut over = model.clone();
        over.class_names[3].push('z');
        assert!(check_class_names(&over.class_names).is_err());
        let name = format!("terrain-test/class-names-over/{}", std::process::id());
        assert!(estimate_service(&node, &name, &ServiceLimits::default(), &over).is_err());
    }

    /// What the rule stands on: iceoryx2's attribute value holds at most
    /// 256 bytes, none of them NUL or ≥ 128.
    #[test]
    fn the_attribute_value_limits_are_iceoryx2s() {
        assert!(AttributeValue::new(&[b'a'; MAX_ATTRIBUTE_BYTES]).is_ok());
        assert!(AttributeValue::new(&[b'a'; MAX_ATTRIBUTE_BYTES + 1]).is_err());
        assert!(AttributeValue::new("Schnee\u{e9}".as_bytes()).is_err());
        assert!(AttributeValue::new(b"a\0b").is_err());
        assert!(AttributeValue::new(b"a b_c-d.e").is_ok());
    }
}
