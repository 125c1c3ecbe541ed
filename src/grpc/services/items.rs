//! `BenchmarkService`: benchmarks, items (streamed) and prompts.

use super::convert::{ItemAsked, ItemsAsked, item_message, prompt_message};
use super::status::status;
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
        let ItemsAsked {
            benchmark,
            items,
            prompt,
        } = request.into_inner().try_into()?;
        // Resolved once: the items and their prompts are of one version, whatever a promote
        // does meanwhile.
        let version = self.0.resolve(&benchmark).await.map_err(status)?;
        let items = self
            .0
            .all_items(&version, &items.filter())
            .await
            .map_err(status)?;
        let prompts = match prompt {
            Some(query) => Some(
                self.0
                    .prompts(&benchmark, &version, &items, &query)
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
        let ItemAsked {
            benchmark,
            id,
            prompt,
        } = request.into_inner().try_into()?;
        let version = self.0.resolve(&benchmark).await.map_err(status)?;
        let item = self.0.item_of(&version, &id).await.map_err(status)?;
        // The prompt is rendered from the item just read, not fetched a second time.
        let prompt = match prompt {
            Some(query) => self
                .0
                .prompts(&benchmark, &version, std::slice::from_ref(&item), &query)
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
