//! The live node's standard parameter services, as `ros2 param list/get/set` use them,
//! inside a private network namespace.
//!
//! The test starts `symtrack node` (namespace `/ptest`, no recording) and calls its
//! `rcl_interfaces` services with ros2-client clients (ServiceMapping::Enhanced, like rclcpp):
//! * `list_parameters` returns exactly the names of [`ros_parameters`] on the same parameter
//!   file and overrides, plus the built-in `use_sim_time`;
//! * `get_parameters` returns every one of them with its type and value (a double, an
//!   integer, a string and a bool checked by name, then all of them), `use_sim_time` false,
//!   and `NotSet` for an unknown name;
//! * `set_parameters` of `track.pad.k0_n_per_m` to another value is rejected (read-only) and
//!   the value stays; the node then exits 0 on SIGTERM (what `ros2 launch` sends after SIGINT;
//!   tests/node_live.rs covers SIGINT).
#![cfg(feature = "node")]

mod netns;
mod node_process;

use node_process::NodeProcess;

use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::service::Client;
use ros2_client::{
    Context, Message, Name, Node, NodeName, NodeOptions, Parameter, ParameterValue, QosProfile,
    ServiceMapping, ServiceTypeName, qos::History,
};
use std::collections::BTreeSet;
use std::path::Path;

use std::time::{Duration, Instant};
use symtrack::config::LoadedParams;
use symtrack::node::params::ros_parameters;

const NODE: &str = "/ptest/symtrack";
const DISCOVERY_TIMEOUT: Duration = Duration::from_secs(30);
const CALL_TIMEOUT: Duration = Duration::from_secs(10);

fn overrides() -> Vec<String> {
    vec!["node.namespace=/ptest".into()]
}

fn loaded() -> LoadedParams {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    symtrack::config::load(&root.join("config/site.yaml"), &overrides()).expect("site.yaml")
}

fn client<Req: Message + Clone + 'static, Resp: Message + 'static>(
    node: &mut Node,
    service: &str,
    type_name: &str,
) -> Client<Req, Resp> {
    let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
    node.create_client::<Req, Resp>(
        ServiceMapping::Enhanced,
        &Name::new(NODE, service).unwrap(),
        &ServiceTypeName::new("rcl_interfaces", type_name),
        qos.clone(),
        qos,
    )
    .unwrap_or_else(|e| panic!("client for {NODE}/{service}: {e:?}"))
}

/// Waits until the client's request writer and response reader matched the node's server.
async fn wait_for<Req: Message + 'static, Resp: Message + 'static>(
    node: &Node,
    client: &Client<Req, Resp>,
    service: &str,
) -> Duration {
    let t = Instant::now();
    tokio::time::timeout(DISCOVERY_TIMEOUT, client.wait_for_service(node))
        .await
        .unwrap_or_else(|_| {
            panic!(
                "service {NODE}/{service} not discovered within {} s",
                DISCOVERY_TIMEOUT.as_secs()
            )
        });
    t.elapsed()
}

/// One request/response; the round trip time is printed and returned with the response.
async fn call<Req: Message + 'static, Resp: Message + 'static>(
    client: &Client<Req, Resp>,
    what: &str,
    request: Req,
) -> (Resp, Duration) {
    let t = Instant::now();
    let resp = tokio::time::timeout(CALL_TIMEOUT, client.async_call_service(request))
        .await
        .unwrap_or_else(|_| panic!("{what}: no response within {} s", CALL_TIMEOUT.as_secs()))
        .unwrap_or_else(|e| panic!("{what}: {e:?}"));
    let rtt = t.elapsed();
    println!("{what}: round trip {:.2} ms", rtt.as_secs_f64() * 1e3);
    (resp, rtt)
}

#[test]
fn parameter_services_list_get_and_reject_set() {
    if !netns::enter("parameter_services_list_get_and_reject_set") {
        return;
    }
    let loaded = loaded();
    let expected = ros_parameters(&loaded.params);
    let expected_value = |n: &str| {
        expected
            .iter()
            .find(|(k, _)| k == n)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("{n} not in ros_parameters"))
    };
    let mut expected_names: BTreeSet<String> = expected.iter().map(|(k, _)| k.clone()).collect();
    assert_eq!(
        expected_names.len(),
        expected.len(),
        "ros_parameters names unique"
    );
    expected_names.insert("use_sim_time".into());

    let t_start = Instant::now();
    let mut args: Vec<String> = ["--params-file", "config/site.yaml"]
        .map(String::from)
        .to_vec();
    for o in overrides() {
        args.extend(["--set".to_string(), o]);
    }
    args.extend(["--no-record", "--run-for", "60"].map(String::from));
    let mut proc = NodeProcess::start(&args);
    assert!(
        proc.wait_for_line(": ready", Duration::from_secs(60)),
        "node never became ready; stderr:\n{}",
        proc.log.join("\n")
    );
    println!("node ready after {:.2} s", t_start.elapsed().as_secs_f64());

    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    {
        let _guard = rt.enter();
        let ctx = Context::new().expect("DDS context");
        let mut node = ctx
            .new_node(
                NodeName::new("/ptest_client", "param_tester").unwrap(),
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .unwrap();
        let spin = rt.spawn(node.spinner().unwrap().spin());
        let list = client::<ListParametersRequest, ListParametersResponse>(
            &mut node,
            "list_parameters",
            "ListParameters",
        );
        let get = client::<GetParametersRequest, GetParametersResponse>(
            &mut node,
            "get_parameters",
            "GetParameters",
        );
        let set = client::<SetParametersRequest, SetParametersResponse>(
            &mut node,
            "set_parameters",
            "SetParameters",
        );

        rt.block_on(async {
            for (d, s) in [
                (wait_for(&node, &list, "list_parameters").await, "list"),
                (wait_for(&node, &get, "get_parameters").await, "get"),
                (wait_for(&node, &set, "set_parameters").await, "set"),
            ] {
                println!("{s}_parameters discovered after {:.2} s", d.as_secs_f64());
            }

            // ros2 param list: every name, no prefix filter, unlimited depth.
            let (resp, _) = call(
                &list,
                "list_parameters",
                ListParametersRequest {
                    prefixes: vec![],
                    depth: 0,
                },
            )
            .await;
            let names: BTreeSet<String> = resp.result.names.iter().cloned().collect();
            assert_eq!(
                names.len(),
                resp.result.names.len(),
                "duplicate names listed"
            );
            for n in [
                "track.pad.k0_n_per_m",
                "node.qos.sensor_data.depth",
                "use_sim_time",
            ] {
                assert!(names.contains(n), "{n} not listed: {names:?}");
            }
            let missing: Vec<_> = expected_names.difference(&names).collect();
            let extra: Vec<_> = names.difference(&expected_names).collect();
            assert!(
                missing.is_empty() && extra.is_empty(),
                "listed names differ from ros_parameters + use_sim_time: \
                 missing {missing:?}, extra {extra:?}"
            );
            println!("list_parameters: {} names", names.len());

            // ros2 param get: one parameter of each scalar type.
            let picks = [
                "track.pad.k0_n_per_m",
                "node.qos.sensor_data.depth",
                "node.name",
                "track.generator.enabled",
            ];
            let (resp, _) = call(
                &get,
                "get_parameters (4)",
                GetParametersRequest {
                    names: picks.iter().map(|s| s.to_string()).collect(),
                },
            )
            .await;
            let got: Vec<ParameterValue> =
                resp.values.into_iter().map(ParameterValue::from).collect();
            assert_eq!(got.len(), picks.len());
            for (n, v) in picks.iter().zip(&got) {
                assert_eq!(*v, expected_value(n), "get {n}");
                println!("get {n} = {v:?}");
            }
            assert!(matches!(got[0], ParameterValue::Double(_)), "{:?}", got[0]);
            assert!(matches!(got[1], ParameterValue::Integer(_)), "{:?}", got[1]);
            assert!(matches!(got[2], ParameterValue::String(_)), "{:?}", got[2]);
            assert!(matches!(got[3], ParameterValue::Boolean(_)), "{:?}", got[3]);
            assert_eq!(got[0], ParameterValue::Double(1.6e7));

            // Every parameter at once, plus use_sim_time and an unknown name.
            let mut all: Vec<String> = expected.iter().map(|(k, _)| k.clone()).collect();
            all.push("use_sim_time".into());
            all.push("no.such.parameter".into());
            let (resp, _) = call(
                &get,
                &format!("get_parameters ({})", all.len()),
                GetParametersRequest { names: all.clone() },
            )
            .await;
            let got: Vec<ParameterValue> =
                resp.values.into_iter().map(ParameterValue::from).collect();
            assert_eq!(got.len(), all.len());
            for ((n, want), v) in expected.iter().zip(&got) {
                assert_eq!(v, want, "get {n}");
            }
            assert_eq!(got[expected.len()], ParameterValue::Boolean(false));
            assert_eq!(got[expected.len() + 1], ParameterValue::NotSet);

            // ros2 param set: rejected, value unchanged.
            let original = expected_value("track.pad.k0_n_per_m");
            let (resp, _) = call(
                &set,
                "set_parameters",
                SetParametersRequest {
                    parameter: vec![
                        Parameter {
                            name: "track.pad.k0_n_per_m".into(),
                            value: ParameterValue::Double(2.0e7),
                        }
                        .into(),
                    ],
                },
            )
            .await;
            assert_eq!(resp.results.len(), 1);
            let r = &resp.results[0];
            println!(
                "set track.pad.k0_n_per_m = 2e7: successful={} reason={:?}",
                r.successful, r.reason
            );
            assert!(!r.successful, "set of a read-only parameter succeeded");
            assert!(
                r.reason.contains("read-only"),
                "reason does not mention read-only: {:?}",
                r.reason
            );
            let (resp, _) = call(
                &get,
                "get_parameters (after set)",
                GetParametersRequest {
                    names: vec!["track.pad.k0_n_per_m".into()],
                },
            )
            .await;
            let got: Vec<ParameterValue> =
                resp.values.into_iter().map(ParameterValue::from).collect();
            assert_eq!(got, vec![original], "value changed by a rejected set");
        });

        node.stop_spinner();
        let _ = rt.block_on(async { tokio::time::timeout(Duration::from_secs(1), spin).await });
    }

    let (status, log) = proc.stop("TERM");
    assert_eq!(
        status,
        Some(0),
        "node exit status after SIGTERM; stderr:\n{}",
        log.join("\n")
    );
    assert!(
        log.iter().any(|l| l.contains("stopped (SIGTERM)")),
        "clean SIGTERM shutdown; stderr:\n{}",
        log.join("\n")
    );
    println!("total {:.2} s", t_start.elapsed().as_secs_f64());
}
