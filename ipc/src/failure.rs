//! iceoryx2's error enums classified by variant, for the decisions the transport takes on
//! them: retry an open-or-create that met a service in transition, and tell a full run
//! (another participant already holds this role) from any other failure.

use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::NotifierCreateError;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};

/// What an iceoryx2 failure means to the transport.
pub trait Failure: std::fmt::Debug {
    /// A service of the run being created or removed by the peer at the same instant:
    /// worth retrying until the deadline.
    fn is_transient(&self) -> bool {
        false
    }
    /// The service or port already has as many participants as it allows: another
    /// process holds this role in the run.
    fn is_full(&self) -> bool {
        false
    }
}

impl Failure for PublishSubscribeOpenOrCreateError {
    fn is_transient(&self) -> bool {
        use PublishSubscribeCreateError as C;
        use PublishSubscribeOpenError as O;
        matches!(
            self,
            Self::SystemInFlux
                | Self::PublishSubscribeOpenError(O::IsMarkedForDestruction | O::HangsInCreation | O::ServiceInCorruptedState)
                | Self::PublishSubscribeCreateError(C::IsBeingCreatedByAnotherInstance | C::HangsInCreation | C::ServiceInCorruptedState)
        )
    }
    fn is_full(&self) -> bool {
        matches!(self, Self::PublishSubscribeOpenError(PublishSubscribeOpenError::ExceedsMaxNumberOfNodes))
    }
}

impl Failure for EventOpenOrCreateError {
    fn is_transient(&self) -> bool {
        use EventCreateError as C;
        use EventOpenError as O;
        matches!(
            self,
            Self::SystemInFlux
                | Self::EventOpenError(O::IsMarkedForDestruction | O::HangsInCreation | O::ServiceInCorruptedState)
                | Self::EventCreateError(C::IsBeingCreatedByAnotherInstance | C::ServiceInCorruptedState)
        )
    }
    fn is_full(&self) -> bool {
        matches!(self, Self::EventOpenError(EventOpenError::ExceedsMaxNumberOfNodes))
    }
}

impl Failure for PublisherCreateError {
    fn is_full(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedPublishers)
    }
}

impl Failure for SubscriberCreateError {
    fn is_full(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedSubscribers)
    }
}

impl Failure for ListenerCreateError {
    fn is_full(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedListeners)
    }
}

impl Failure for NotifierCreateError {
    fn is_full(&self) -> bool {
        matches!(self, Self::ExceedsMaxSupportedNotifiers)
    }
}

/// Retries `f` while it fails transiently and `deadline` has not passed, sleeping `poll`
/// between attempts.
pub fn retry<T, E: Failure>(deadline: std::time::Instant, poll: std::time::Duration, mut f: impl FnMut() -> Result<T, E>) -> Result<T, E> {
    loop {
        match f() {
            Err(e) if e.is_transient() && std::time::Instant::now() < deadline => std::thread::sleep(poll),
            other => return other,
        }
    }
}
