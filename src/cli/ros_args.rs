//! The `--ros-args` tail that `ros2 run` / `ros2 launch` append, rewritten into symtrack's own
//! flags (pure argument rewriting: available with or without the `node` feature).

/// Rewrites a `--ros-args …` tail (ROS 2 launch/run conventions) into our flags:
/// `--params-file F` → `--params F`, `-p name:=value` → `--set name=value`,
/// `-r __node:=N` / `-r __ns:=/NS` → `--set node.name=N` / `--set node.namespace=/NS`.
/// Topic remaps (`-r from:=to`), `--log-level` and `--enclave` are not supported and are
/// reported on stderr; the tail ends at `--`.
pub fn translate_ros_args(args: Vec<String>) -> Vec<String> {
    let Some(start) = args.iter().position(|a| a == "--ros-args") else {
        return args;
    };
    let mut out: Vec<String> = args[..start].to_vec();
    let mut i = start + 1;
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
                        out.push("--set".into());
                        out.push(format!("node.name={n}"));
                    }
                    Some(("__ns", ns)) => {
                        out.push("--set".into());
                        out.push(format!("node.namespace={ns}"));
                    }
                    _ => eprintln!(
                        "symtrack: --ros-args remap {:?} ignored: set node.topics.* in the parameter file",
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
}
