//! Who a request acts for. Every session and job records its owner's name; a request sees
//! and changes only its owner's (others' answer 404, as if they did not exist), except an
//! admin's, which sees all. A server without a token file runs on loopback only, and every
//! request there is the local operator: the [`ANONYMOUS`] owner with admin rights.

use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::response::Response;

/// The owner of what was made without a token, and of job records written before owners
/// were recorded.
pub const ANONYMOUS: &str = "anonymous";

/// What a token may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Its own sessions and jobs.
    User,
    /// Everyone's sessions and jobs, and `/metrics`.
    Admin,
}

/// The owner a request acts for, put in the request's extensions by the auth middleware.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Owner {
    name: Arc<str>,
    role: Role,
    /// True for the tokenless loopback operator, whom per-owner quotas do not bind.
    local: bool,
}

impl Owner {
    /// The operator of a loopback server without tokens.
    pub fn local() -> Self {
        Owner {
            name: ANONYMOUS.into(),
            role: Role::Admin,
            local: true,
        }
    }

    /// The owner a stored record names (a restored session's): the loopback operator for
    /// `anonymous`, else a user (quotas bind it as they bound its token).
    pub fn of_record(name: &str) -> Self {
        if name == ANONYMOUS {
            Owner::local()
        } else {
            Owner::new(name.into(), Role::User)
        }
    }

    /// The owner a valid token names.
    pub fn new(name: Arc<str>, role: Role) -> Self {
        Owner {
            name,
            role,
            local: false,
        }
    }

    /// The owner's name, as sessions and job records store it.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The shared name, for records that keep it.
    pub fn name_arc(&self) -> Arc<str> {
        self.name.clone()
    }

    /// Whether this is an admin.
    pub fn is_admin(&self) -> bool {
        self.role == Role::Admin
    }

    /// Whether this owner may see and change what `owner` owns.
    pub fn sees(&self, owner: &str) -> bool {
        self.is_admin() || *self.name == *owner
    }

    /// Whether per-owner quotas and the rate limit apply (to every token holder).
    pub fn quotas_apply(&self) -> bool {
        !self.local
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Owner {
    type Rejection = Response;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Response> {
        // The auth middleware runs before every route; without its mark, fail closed.
        parts
            .extensions
            .get::<Owner>()
            .cloned()
            .ok_or_else(|| super::auth::unauthorized(false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn users_see_their_own_and_admins_see_all() {
        let alice = Owner::new("alice".into(), Role::User);
        let ops = Owner::new("ops".into(), Role::Admin);
        assert!(alice.sees("alice") && !alice.sees("bob") && !alice.sees(ANONYMOUS));
        assert!(ops.sees("alice") && ops.sees(ANONYMOUS));
        assert!(Owner::local().sees("alice") && !Owner::local().quotas_apply());
        assert!(alice.quotas_apply() && ops.quotas_apply());
    }
}
