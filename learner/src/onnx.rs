//! A policy as an ONNX model, for deployment: the deterministic action the
//! actors' `eval` takes, from a raw observation to the command the arm's
//! controller applies, in one graph:
//!
//! ```text
//! observation [batch, observation_dim]   (raw, as the environment gives it)
//!   → (x − mean) / sqrt(var + ε), clipped to ±clip   (the policy's observation normaliser, if it has one)
//!   → Gemm → tanh|relu → … → Gemm                    (the policy MLP)
//!   → the first action_dim outputs                   (the Gaussian's mean; a network head's log-std dropped)
//!   → clipped to ±[control.max_tool_speed_y_m_s, control.max_angular_speed_rad_s]
//! action [batch, 2]                                  (v_y in m/s, ω in rad/s, as the actor clips them)
//! ```
//!
//! Written by hand in the protobuf wire format ([`crate::protobuf`]) with
//! the field numbers of ONNX's `onnx.proto` (IR version 8, the default
//! operator set at version 13): only what these operators need.

use std::path::Path;

use grasp_protocol::policy::{at_shipped_precision, PolicySnapshot, StdParameterisation};

use crate::protobuf::{bytes, int};

/// The ONNX IR version written.
pub const IR_VERSION: i64 = 8;
/// The default domain's operator set version the graph uses.
pub const OPSET_VERSION: i64 = 13;
/// The graph's input: raw observations `[batch, observation_dim]`, f32.
pub const INPUT_NAME: &str = "observation";
/// The graph's output: clipped actions `[batch, action_dim]` (m/s, rad/s), f32.
pub const OUTPUT_NAME: &str = "action";

/// ONNX's `TensorProto.DataType`.
const FLOAT: i64 = 1;
const INT64: i64 = 7;
/// ONNX's `AttributeProto.AttributeType.INT`.
const ATTRIBUTE_INT: i64 = 2;

/// Writing the ONNX file failed.
#[derive(Debug, thiserror::Error)]
pub enum OnnxExportError {
    /// The action limits do not match the policy's actions.
    #[error("{got} action limits for a policy of {expected} actions")]
    ActionLimits {
        /// Limits given.
        got: usize,
        /// The policy's `action_dim`.
        expected: usize,
    },
    /// The file could not be written.
    #[error("cannot write the ONNX model {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Writes `policy`'s deterministic, clipped action as an ONNX model to
/// `path`; `action_limits` are the actor's clip per action entry (m/s,
/// rad/s: `control.max_tool_speed_y_m_s`, `control.max_angular_speed_rad_s`).
pub fn export(policy: &PolicySnapshot, action_limits: &[f64], path: &Path) -> Result<(), OnnxExportError> {
    let model = encode(policy, action_limits)?;
    std::fs::write(path, model).map_err(|source| OnnxExportError::Write { path: path.display().to_string(), source })
}

/// The serialised `ModelProto`.
pub fn encode(policy: &PolicySnapshot, action_limits: &[f64]) -> Result<Vec<u8>, OnnxExportError> {
    let layout = policy.layout();
    let a = layout.action_dim;
    if action_limits.len() != a {
        return Err(OnnxExportError::ActionLimits { got: action_limits.len(), expected: a });
    }
    let mut graph = Graph::default();
    let mut x = INPUT_NAME.to_owned();

    // The observation normaliser, as the actors apply it.
    if let Some(n) = policy.normaliser() {
        let dim = layout.observation_dim;
        let mean: Vec<f32> = n.statistics.mean.iter().map(|&m| m as f32).collect();
        let std: Vec<f32> =
            n.statistics.var.iter().map(|&v| (at_shipped_precision(v) + n.epsilon).sqrt() as f32).collect();
        graph.floats("normaliser.mean", &[dim as i64], &mean);
        graph.floats("normaliser.std", &[dim as i64], &std);
        graph.floats("normaliser.clip_min", &[], &[-(n.clip as f32)]);
        graph.floats("normaliser.clip_max", &[], &[n.clip as f32]);
        x = graph.node("Sub", &[&x, "normaliser.mean"], "normaliser.centred", &[]);
        x = graph.node("Div", &[&x, "normaliser.std"], "normaliser.scaled", &[]);
        x = graph.node("Clip", &[&x, "normaliser.clip_min", "normaliser.clip_max"], "normalised", &[]);
    }

    // The MLP: every layer a Gemm with the flat vector's row-major
    // [output, input] weights (transB), the activation between layers.
    let mlp = layout.mlp();
    let layers = mlp.layers();
    let activation = match mlp.activation {
        grasp_protocol::policy::Activation::Relu => "Relu",
        grasp_protocol::policy::Activation::Tanh => "Tanh",
    };
    let weights = policy.weights();
    for (i, l) in layers.iter().enumerate() {
        let k = i + 1;
        let (w, b) = (format!("policy.fc{k}.weight"), format!("policy.fc{k}.bias"));
        graph.floats(&w, &[l.output as i64, l.input as i64], &weights[l.weight_offset..][..l.weight_len()]);
        graph.floats(&b, &[l.output as i64], &weights[l.bias_offset..][..l.output]);
        x = graph.node("Gemm", &[&x, &w, &b], &format!("fc{k}"), &[("transB", 1)]);
        if i + 1 < layers.len() {
            x = graph.node(activation, &[&x], &format!("fc{k}.{}", activation.to_lowercase()), &[]);
        }
    }

    // The mean: a network head's outputs are the mean, then the log-std.
    if let StdParameterisation::NetworkHead { .. } = layout.std {
        graph.int64s("mean.starts", &[0]);
        graph.int64s("mean.ends", &[a as i64]);
        graph.int64s("mean.axes", &[1]);
        x = graph.node("Slice", &[&x, "mean.starts", "mean.ends", "mean.axes"], "mean", &[]);
    }

    // Clipped as the actor's controller clips it.
    let hi: Vec<f32> = action_limits.iter().map(|&l| l as f32).collect();
    let lo: Vec<f32> = hi.iter().map(|h| -h).collect();
    graph.floats("action.max", &[a as i64], &hi);
    graph.floats("action.min", &[a as i64], &lo);
    let below = graph.node("Min", &[&x, "action.max"], "action.below_max", &[]);
    graph.node("Max", &[&below, "action.min"], OUTPUT_NAME, &[]);

    let mut g = Vec::new();
    for node in &graph.nodes {
        bytes(1, node, &mut g);
    }
    bytes(2, b"grasp_policy", &mut g);
    for tensor in &graph.initializers {
        bytes(5, tensor, &mut g);
    }
    bytes(11, &value_info(INPUT_NAME, layout.observation_dim), &mut g);
    bytes(12, &value_info(OUTPUT_NAME, a), &mut g);

    let mut model = Vec::new();
    int(1, IR_VERSION, &mut model);
    bytes(2, b"grasp learner export-policy", &mut model);
    bytes(3, env!("CARGO_PKG_VERSION").as_bytes(), &mut model);
    let mut opset = Vec::new();
    bytes(1, b"", &mut opset);
    int(2, OPSET_VERSION, &mut opset);
    bytes(8, &opset, &mut model);
    bytes(7, &g, &mut model);
    for (k, v) in [
        ("grasp.policy_layout_fingerprint", format!("{:016x}", layout.fingerprint())),
        ("grasp.policy_version", policy.policy_version().to_string()),
    ] {
        let mut entry = Vec::new();
        bytes(1, k.as_bytes(), &mut entry);
        bytes(2, v.as_bytes(), &mut entry);
        bytes(14, &entry, &mut model);
    }
    Ok(model)
}

/// Nodes and initialisers, encoded as they are added.
#[derive(Default)]
struct Graph {
    nodes: Vec<Vec<u8>>,
    initializers: Vec<Vec<u8>>,
}

impl Graph {
    /// A `TensorProto` of f32 values (raw little-endian data).
    fn floats(&mut self, name: &str, dims: &[i64], values: &[f32]) {
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensor(name, dims, FLOAT, &raw);
    }

    /// A 1-D `TensorProto` of int64 values.
    fn int64s(&mut self, name: &str, values: &[i64]) {
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.tensor(name, &[values.len() as i64], INT64, &raw);
    }

    fn tensor(&mut self, name: &str, dims: &[i64], data_type: i64, raw: &[u8]) {
        let mut t = Vec::new();
        for &d in dims {
            int(1, d, &mut t);
        }
        int(2, data_type, &mut t);
        bytes(8, name.as_bytes(), &mut t);
        bytes(9, raw, &mut t);
        self.initializers.push(t);
    }

    /// A `NodeProto` of `op` on `inputs` with integer attributes; returns
    /// its output's name (`output`).
    fn node(&mut self, op: &str, inputs: &[&str], output: &str, attributes: &[(&str, i64)]) -> String {
        let mut n = Vec::new();
        for input in inputs {
            bytes(1, input.as_bytes(), &mut n);
        }
        bytes(2, output.as_bytes(), &mut n);
        bytes(3, output.as_bytes(), &mut n);
        bytes(4, op.as_bytes(), &mut n);
        for (name, value) in attributes {
            let mut attribute = Vec::new();
            bytes(1, name.as_bytes(), &mut attribute);
            int(3, *value, &mut attribute);
            int(20, ATTRIBUTE_INT, &mut attribute);
            bytes(5, &attribute, &mut n);
        }
        self.nodes.push(n);
        output.to_owned()
    }
}

/// A `ValueInfoProto` of an f32 tensor `[batch, width]`.
fn value_info(name: &str, width: usize) -> Vec<u8> {
    let mut shape = Vec::new();
    let mut batch = Vec::new();
    bytes(2, b"batch", &mut batch);
    bytes(1, &batch, &mut shape);
    let mut columns = Vec::new();
    int(1, width as i64, &mut columns);
    bytes(1, &columns, &mut shape);
    let mut tensor = Vec::new();
    int(1, FLOAT, &mut tensor);
    bytes(2, &shape, &mut tensor);
    let mut ty = Vec::new();
    bytes(1, &tensor, &mut ty);
    let mut info = Vec::new();
    bytes(1, name.as_bytes(), &mut info);
    bytes(2, &ty, &mut info);
    info
}
