//! `BenchmarkService`: benchmarks, items (streamed) and prompts.

use super::convert::{benchmark_ref, item_message, optional, prompt_message, prompt_request};
use super::status::status;
use crate::domain::ItemFilter;
use crate::grpc::pb;
use crate::service::Service;
use std::pin::Pin;
use tokio_stream::Stream;
use tonic::{Request, Response, Status};

/// `BenchmarkService`.
#[derive(Clone)]
pub struct Benchmarks(pub Service);

type ItemStream = Pin<Box<dyn Stream<Item = Result<pb::Item, Status>> + Send>>;

#[tonic::async_trait]
impl pb::benchmark_service_server::BenchmarkService for Benchmarks {
    async fn list_benchmarks(
        &self,
        _request: Request<pb::ListBenchmarksRequest>,
    ) -> Result<Response<pb::ListBenchmarksResponse>, Status> {
        let benchmarks = self.0.benchmarks().await.map_err(status)?;
        Ok(Response::new(pb::ListBenchmarksResponse {
            benchmarks: benchmarks
                .into_iter()
                .map(|b| {
                    let crate::service::BenchmarkSummary {
                        id,
                        name,
                        version,
                        description,
                        metrics,
                        current,
                        splits,
                    } = b;
                    pb::Benchmark {
                        id,
                        name,
                        version,
                        description,
                        metrics,
                        current,
                        splits: splits
                            .into_iter()
                            .map(|(s, n)| (s.to_string(), n))
                            .collect(),
                    }
                })
                .collect(),
        }))
    }

    type ListItemsStream = ItemStream;

    async fn list_items(
        &self,
        request: Request<pb::ListItemsRequest>,
    ) -> Result<Response<ItemStream>, Status> {
        let pb::ListItemsRequest {
            benchmark,
            split,
            setting,
            category,
            domain,
            horizon,
            prompt_style,
            coord_mode,
            version,
        } = request.into_inner();
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let asked = prompt_request(prompt_style, coord_mode)?;
        let filter = ItemFilter {
            split: optional("split", split)?,
            setting: optional("setting", setting)?,
            category: optional("category", category)?,
            domain: optional("domain", domain)?,
            horizon: optional("horizon", horizon)?,
        };
        // Resolved once: the items and their prompts are of one version, whatever a promote
        // does meanwhile.
        let version = self.0.resolve(&benchmark).await.map_err(status)?;
        let items = self.0.all_items(&version, &filter).await.map_err(status)?;
        let prompts = match asked {
            Some((style, mode)) => Some(
                self.0
                    .prompts(&benchmark, &version, &items, style, mode)
                    .await
                    .map_err(status)?,
            ),
            None => None,
        };
        let mut prompts = prompts.map(Vec::into_iter);
        let messages: Vec<Result<pb::Item, Status>> = items
            .into_iter()
            .map(|v| {
                let prompt = prompts.as_mut().and_then(Iterator::next);
                item_message(&v).map(|mut m| {
                    m.prompt = prompt.map(prompt_message);
                    m
                })
            })
            .collect();
        let stream = tokio_stream::iter(messages);
        Ok(Response::new(Box::pin(stream)))
    }

    async fn get_item(
        &self,
        request: Request<pb::GetItemRequest>,
    ) -> Result<Response<pb::Item>, Status> {
        let pb::GetItemRequest {
            benchmark,
            id,
            prompt_style,
            coord_mode,
            version,
        } = request.into_inner();
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let asked = prompt_request(prompt_style, coord_mode)?;
        let version = self.0.resolve(&benchmark).await.map_err(status)?;
        let item = self.0.item_of(&version, &id).await.map_err(status)?;
        // The prompt is rendered from the item just read, not fetched a second time.
        let prompt = match asked {
            Some((style, mode)) => self
                .0
                .prompts(
                    &benchmark,
                    &version,
                    std::slice::from_ref(&item),
                    style,
                    mode,
                )
                .await
                .map_err(status)?
                .pop(),
            None => None,
        };
        let mut message = item_message(&item)?;
        message.prompt = prompt.map(prompt_message);
        Ok(Response::new(message))
    }
}
