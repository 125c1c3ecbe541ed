//! The rules both transports share, checked over both: one bearer parser (a malformed
//! `Authorization` is refused alike over HTTP and gRPC, never read as an anonymous call), one
//! visibility rule (what a caller cannot read does not exist for changing either), and a
//! submission's change by its owner as one transaction (it lands whole or not at all).

use chronograph_testkit as common;

use chronograph::grpc::pb;
use common::{TestServer, conformance, submission_body};
use pb::submission_service_client::SubmissionServiceClient;
use serde_json::{Value, json};
use tonic::Code;
use tonic::metadata::MetadataValue;
use tonic::transport::Channel;

const SUBMISSIONS: &str = "/api/v1/benchmarks/cgtest/submissions";

async fn case101() -> TestServer {
    TestServer::start(&[conformance("case-101").join("bundle")], 2, |_| {}).await
}

async fn submissions(s: &TestServer) -> SubmissionServiceClient<Channel> {
    let channel = Channel::from_shared(s.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    SubmissionServiceClient::new(channel)
}

/// A GetSubmission request with this `authorization` entry (none when `None`).
fn get_request(id: &str, authorization: Option<&str>) -> tonic::Request<pb::GetSubmissionRequest> {
    let mut r = tonic::Request::new(pb::GetSubmissionRequest { id: id.into() });
    if let Some(value) = authorization {
        r.metadata_mut()
            .insert("authorization", MetadataValue::try_from(value).unwrap());
    }
    r
}

/// Submits case-101's sft predictions as `token`; returns the submission's id.
async fn submit(s: &TestServer, token: &str, public: bool, model: &str) -> String {
    let (status, _, reply) = s
        .post(
            SUBMISSIONS,
            Some(token),
            &submission_body("case-101", "sft", public, model),
        )
        .await;
    assert_eq!(status, 201, "{reply}");
    reply["id"].as_str().unwrap().to_string()
}

async fn get_with(s: &TestServer, path: &str, authorization: &str) -> u16 {
    s.client
        .get(s.url(path))
        .header("authorization", authorization)
        .send()
        .await
        .unwrap()
        .status()
        .as_u16()
}

#[tokio::test]
async fn a_malformed_authorization_is_unauthenticated_over_both_transports() {
    let s = case101().await;
    let id = submit(&s, &s.tokens[0], true, "Model A").await;
    let path = format!("/api/v1/submissions/{id}");
    let mut grpc = submissions(&s).await;

    // A public submission reads without a token, over both.
    assert_eq!(s.get(&path).await.0, 200);
    grpc.get_submission(get_request(&id, None)).await.unwrap();

    for malformed in [
        "Basic dGVhbTpwdw==",
        "Bearer ",
        "Bearer    ",
        "Token abc",
        "bearer",
    ] {
        assert_eq!(
            get_with(&s, &path, malformed).await,
            401,
            "HTTP, `{malformed}`"
        );
        let refused = grpc
            .get_submission(get_request(&id, Some(malformed)))
            .await
            .expect_err(malformed);
        assert_eq!(refused.code(), Code::Unauthenticated, "gRPC, `{malformed}`");
    }
    // A well-formed token that is not a team's is refused alike too.
    assert_eq!(get_with(&s, &path, "Bearer nope").await, 401);
    let refused = grpc
        .get_submission(get_request(&id, Some("Bearer nope")))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::Unauthenticated);
    s.stop().await;
}

#[tokio::test]
async fn a_hidden_or_private_submission_is_absent_for_reading_and_for_changing() {
    let s = case101().await;
    let (a, b) = (s.tokens[0].clone(), s.tokens[1].clone());
    let mut grpc = submissions(&s).await;
    let bearer_b = format!("Bearer {b}");

    // Public and visible: another team reads it, and may not change it (403: it can see it).
    let id = submit(&s, &a, true, "Model A").await;
    let path = format!("/api/v1/submissions/{id}");
    assert_eq!(s.get_as(&path, &b).await.0, 200);
    let (status, body) = s.patch(&path, &b, &json!({"name": "mine now"})).await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (403, Some("forbidden")),
        "{body}"
    );

    // Hidden by an administrator: 404 to the other team on GET and PATCH alike, over both
    // transports, exactly as for an id that does not exist; its own team still sees it.
    s.service.set_flags(&id, None, Some(true)).await.unwrap();
    let missing = "/api/v1/submissions/sub_000000000000000000000000";
    let (absent_status, absent) = s.patch(missing, &b, &json!({"name": "x"})).await;
    assert_eq!(absent_status, 404);
    assert_eq!(s.get_as(&path, &b).await.0, 404);
    let (status, body) = s.patch(&path, &b, &json!({"name": "mine now"})).await;
    assert_eq!(status, 404, "{body}");
    assert_eq!(
        body["error"]["message"]
            .as_str()
            .map(|m| m.replace(&id, "ID")),
        absent["error"]["message"]
            .as_str()
            .map(|m| m.replace("sub_000000000000000000000000", "ID"))
    );
    let refused = grpc
        .get_submission(get_request(&id, Some(&bearer_b)))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::NotFound);
    assert_eq!(s.get_as(&path, &a).await.0, 200);

    // Private: the same answers.
    let private = submit(&s, &a, false, "Model B").await;
    let path = format!("/api/v1/submissions/{private}");
    assert_eq!(s.get_as(&path, &b).await.0, 404);
    assert_eq!(s.patch(&path, &b, &json!({"public": true})).await.0, 404);
    let refused = grpc
        .get_submission(get_request(&private, Some(&bearer_b)))
        .await
        .unwrap_err();
    assert_eq!(refused.code(), Code::NotFound);
    s.stop().await;
}

#[tokio::test]
async fn a_change_to_a_submission_lands_whole_or_not_at_all() {
    let s = case101().await;
    let a = s.tokens[0].clone();
    let id = submit(&s, &a, false, "Model A").await;
    let path = format!("/api/v1/submissions/{id}");

    // The last write of the change fails (a trigger of the test refuses the entry flag), after
    // the visibility and the name were written in the same request.
    let db = s.dir.path().join("chronograph.db");
    let options = sqlx::sqlite::SqliteConnectOptions::new().filename(&db);
    let pool = sqlx::SqlitePool::connect_with(options).await.unwrap();
    sqlx::query(
        "CREATE TRIGGER refuse_entry BEFORE UPDATE OF entry ON submissions
         BEGIN SELECT RAISE(ABORT, 'injected failure'); END",
    )
    .execute(&pool)
    .await
    .unwrap();
    let change = json!({"public": true, "name": "Model A v2", "entry": true});
    let (status, body) = s.patch(&path, &a, &change).await;
    assert_eq!(status, 500, "{body}");
    assert!(
        !body.to_string().contains("injected"),
        "a 500 tells nothing: {body}"
    );

    // Nothing of it landed.
    let (status, view) = s.get_as(&path, &a).await;
    assert_eq!(status, 200);
    assert_eq!(
        (&view["public"], &view["model"]["name"]),
        (&Value::Bool(false), &json!("Model A")),
        "a failed change left part of itself behind: {view}"
    );

    // Without the failure the same change lands whole.
    sqlx::query("DROP TRIGGER refuse_entry")
        .execute(&pool)
        .await
        .unwrap();
    let (status, view) = s.patch(&path, &a, &change).await;
    assert_eq!(status, 200, "{view}");
    assert_eq!(
        (&view["public"], &view["model"]["name"]),
        (&Value::Bool(true), &json!("Model A v2"))
    );
    pool.close().await;
    s.stop().await;
}
