//! Who is calling: the one bearer parser both transports use, team tokens by scope, the
//! administrator's token, and the one rule of who may see a submission.

use super::Service;
use crate::error::{Error, Result};
use crate::store::{Scope, SubmissionRecord, Team};
use sha2::{Digest, Sha256};

/// The token of a request's `Authorization` headers (HTTP) or `authorization` metadata
/// entries (gRPC), all of them: none when there is no such header, the token of one
/// `Bearer <token>`, and `Unauthenticated` for anything else (another scheme, an empty token,
/// bytes that are not text, or more than one header, which would leave the choice of team to
/// whichever copy a proxy or a server reads). Both transports call this one parser, so a
/// malformed header is refused alike over both instead of being read as anonymous.
pub fn bearer_token<'a>(mut headers: impl Iterator<Item = &'a [u8]>) -> Result<Option<&'a str>> {
    let Some(value) = headers.next() else {
        return Ok(None);
    };
    if headers.next().is_some() {
        return Err(Error::Unauthenticated);
    }
    std::str::from_utf8(value)
        .ok()
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(Some)
        .ok_or(Error::Unauthenticated)
}

/// Who may see a stored submission: its own team always; anyone else only while it is public
/// and not hidden by an administrator. To everyone else it does not exist (404 on reading and
/// on changing alike, so that neither tells a hidden or private submission from a missing one).
pub(super) fn visible_to(record: &SubmissionRecord, caller: Option<&Team>) -> bool {
    owns(record, caller) || (record.public && !record.hidden)
}

/// Whether the caller is the submission's team.
pub(super) fn owns(record: &SubmissionRecord, caller: Option<&Team>) -> bool {
    caller.is_some_and(|t| t.pk == record.team_pk)
}

impl Service {
    /// The team a bearer token belongs to, for everything but rewards: a reward-scoped token
    /// is refused here, so a route reaches a reward token only by asking for it
    /// (`authenticate_reward`).
    pub async fn authenticate(&self, token: Option<&str>) -> Result<Team> {
        let team = self.team_of(token).await?;
        match team.scope {
            Scope::Full => Ok(team),
            Scope::Reward => Err(Error::Forbidden(
                "this token is scoped to rewards (RewardService, /get_reward): use the team's \
                 own token"
                    .into(),
            )),
        }
    }

    /// The team of a token of any scope: for the reward routes only, which remember it for
    /// `rewards.refresh_ms` (components::rewards says how a change reaches them).
    pub async fn authenticate_reward(&self, token: Option<&str>) -> Result<Team> {
        let token = token.ok_or(Error::Unauthenticated)?;
        self.inner
            .rewards
            .team(token, async {
                Ok(self.inner.store.team_by_token(token).await?)
            })
            .await?
            .ok_or(Error::Unauthenticated)
    }

    /// The team of a token of any scope, read from the database.
    async fn team_of(&self, token: Option<&str>) -> Result<Team> {
        let token = token.ok_or(Error::Unauthenticated)?;
        self.inner
            .store
            .team_by_token(token)
            .await?
            .ok_or(Error::Unauthenticated)
    }

    /// Checks an administrator's bearer token against `admin.token` (in constant time).
    pub fn authorize_admin(&self, token: Option<&str>) -> Result<()> {
        use subtle::ConstantTimeEq;
        let expected = self.inner.admin.token.as_bytes();
        if expected.is_empty() {
            return Err(Error::Forbidden(
                "administration over HTTP is disabled: set admin.token (the command line always works)".into(),
            ));
        }
        let given = token.ok_or(Error::Unauthenticated)?.as_bytes();
        let expected_hash = Sha256::digest(expected);
        let given_hash = Sha256::digest(given);
        if bool::from(expected_hash.ct_eq(&given_hash)) {
            Ok(())
        } else {
            Err(Error::Unauthenticated)
        }
    }
}
