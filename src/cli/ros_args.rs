//! The `--ros-args` tail that `ros2 run` / `ros2 launch` append, rewritten into symtrack's own
//! flags (pure argument rewriting: available with or without the `node` feature).

/// Rewrites a `--ros-args …` tail (ROS 2 launch/run conventions) into our flags:
/// `--params-file F` → `--params F`, `-p name:=value` → `--set name=value`,
/// `-r __node:=N` / `-r __ns:=/NS` → `--set node.name=N` / `--set node.namespace=/NS`,
/// topic remaps `-r from:=to` → `--remap from:=to` (applied to `node.topics.*` and the Imu
/// topics after loading). A node-scoped remap `node:from:=to` is kept only for our node name
/// (`symtrack` or `-r __node`'s). `--log-level` and `--enclave` are not supported and are
/// reported on stderr; the tail ends at `--`.
pub fn translate_ros_args(args: Vec<String>) -> Vec<String> {
    let Some(start) = args.iter().position(|a| a == "--ros-args") else {
        return args;
    };
    let mut out: Vec<String> = args[..start].to_vec();
    let mut i = start + 1;
    let mut node_name = "symtrack".to_string();
    let mut scoped: Vec<(String, String)> = Vec::new();
    while i < args.len() {
        let a = args[i].as_str();
        let next = args.get(i + 1).cloned();
        match a {
            "--" => {
                out.extend_from_slice(&args[i + 1..]);
                break;
            }
            "--params-file" => {
                if let Some(f) = next {
                    out.push("--params".into());
                    out.push(f);
                }
                i += 1;
            }
            "-p" | "--param" => {
                if let Some(kv) = next {
                    out.push("--set".into());
                    out.push(kv.replacen(":=", "=", 1));
                }
                i += 1;
            }
            "-r" | "--remap" => {
                match next.as_deref().and_then(|r| r.split_once(":=")) {
                    Some(("__node" | "__name", n)) => {
                        node_name = n.to_string();
                        out.push("--set".into());
                        out.push(format!("node.name={n}"));
                    }
                    Some(("__ns", ns)) => {
                        out.push("--set".into());
                        out.push(format!("node.namespace={ns}"));
                    }
                    Some((from, to)) if !from.is_empty() && !to.is_empty() => {
                        match from.split_once(':') {
                            // `node:from:=to` applies to that node only (decided below).
                            Some((n, f)) => scoped.push((n.to_string(), format!("{f}:={to}"))),
                            None => {
                                out.push("--remap".into());
                                out.push(format!("{from}:={to}"));
                            }
                        }
                    }
                    _ => eprintln!(
                        "symtrack: --ros-args remap {:?} ignored: expected FROM:=TO",
                        next.unwrap_or_default()
                    ),
                }
                i += 1;
            }
            "--log-level" | "-e" | "--enclave" => {
                eprintln!("symtrack: --ros-args {a} ignored");
                i += 1;
            }
            other => eprintln!("symtrack: --ros-args {other:?} ignored"),
        }
        i += 1;
    }
    for (n, rule) in scoped {
        if n == node_name {
            // Before a `--` tail's arguments would be wrong only if they were positional;
            // ours are all flags, so appending is fine.
            out.push("--remap".into());
            out.push(rule);
        } else {
            eprintln!(
                "symtrack: --ros-args remap {n}:{rule} is for node {n}, not {node_name}: ignored"
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::translate_ros_args;

    fn v(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn ros_args_tail_becomes_our_flags() {
        let got = translate_ros_args(v(
            "symtrack node --run-for 3 --ros-args -r __node:=mon -r __ns:=/wayside \
             --params-file /tmp/p.yaml -p node.pipeline.tick_s:=0.5 --log-level info -- --no-record",
        ));
        assert_eq!(
            got,
            v(
                "symtrack node --run-for 3 --set node.name=mon --set node.namespace=/wayside \
               --params /tmp/p.yaml --set node.pipeline.tick_s=0.5 --no-record"
            )
        );
        assert_eq!(translate_ros_args(v("symtrack node")), v("symtrack node"));
    }

    #[test]
    fn topic_remaps_become_remap_flags_node_scoped_ones_only_for_this_node() {
        let got = translate_ros_args(v(
            "symtrack node --ros-args -r __node:=mon -r acceleration:=/site/acc \
             --remap /symtrack/train_passage:=/site/passage -r mon:track_state:=/site/track \
             -r other:diagnostics:=/x",
        ));
        assert_eq!(
            got,
            v(
                "symtrack node --set node.name=mon --remap acceleration:=/site/acc \
               --remap /symtrack/train_passage:=/site/passage --remap track_state:=/site/track"
            )
        );
    }
}
