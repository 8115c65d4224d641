//! `unrep.read_log`: every channel of a run.mcap as columns.

use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One channel's messages as columns: numbers (and booleans as 0/1) in
/// `floats`, text in `texts`, a field a message lacks as NaN or None.
#[derive(Default)]
struct Channel {
    n: usize,
    log_time_s: Vec<f64>,
    sequence: Vec<f64>,
    floats: BTreeMap<String, Vec<f64>>,
    texts: BTreeMap<String, Vec<Option<String>>>,
}

impl Channel {
    fn push(&mut self, log_time_ns: u64, sequence: u32, data: &[u8]) {
        self.log_time_s.push(log_time_ns as f64 * 1e-9);
        self.sequence.push(f64::from(sequence));
        if let Ok(v) = serde_json::from_slice::<serde_json::Value>(data) {
            self.flatten("", &v);
        }
        self.n += 1;
        let n = self.n;
        for c in self.floats.values_mut() {
            c.resize(n, f64::NAN);
        }
        for c in self.texts.values_mut() {
            c.resize(n, None);
        }
    }

    fn flatten(&mut self, prefix: &str, v: &serde_json::Value) {
        use serde_json::Value;
        let n = self.n;
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    self.flatten(&key, x);
                }
            }
            Value::Number(x) => {
                let c = self.floats.entry(prefix.to_string()).or_default();
                c.resize(n, f64::NAN);
                c.push(x.as_f64().unwrap_or(f64::NAN));
            }
            Value::Bool(b) => {
                let c = self.floats.entry(prefix.to_string()).or_default();
                c.resize(n, f64::NAN);
                c.push(f64::from(u8::from(*b)));
            }
            Value::String(t) => {
                let c = self.texts.entry(prefix.to_string()).or_default();
                c.resize(n, None);
                c.push(Some(t.clone()));
            }
            // Lists (a scene's entities, a snapshot's arrays) and nulls are
            // left out: no column fits them.
            Value::Array(_) | Value::Null => {}
        }
    }
}

/// Every channel of the MCAP log at `path`: topic -> (columns, texts,
/// whether the log ended before its footer). A log cut short (a killed
/// recorder) is read up to where it ends.
#[pyfunction]
pub(crate) fn read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, PyDict>, bool)> {
    let (channels, truncated) = py.detach(|| -> PyResult<_> {
        let buf = std::fs::read(&path)
            .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
        let mut channels: BTreeMap<String, Channel> = BTreeMap::new();
        let mut truncated = false;
        let stream = mcap::MessageStream::new(&buf).map_err(|e| {
            PyValueError::new_err(format!("{}: not an MCAP file: {e}", path.display()))
        })?;
        for m in stream {
            match m {
                Ok(m) => channels
                    .entry(m.channel.topic.clone())
                    .or_default()
                    .push(m.log_time, m.sequence, &m.data),
                Err(_) => {
                    truncated = true;
                    break;
                }
            }
        }
        Ok((channels, truncated))
    })?;
    let out = PyDict::new(py);
    for (topic, c) in channels {
        let cols = PyDict::new(py);
        cols.set_item("log_time_s", PyArray1::from_vec(py, c.log_time_s))?;
        cols.set_item("sequence", PyArray1::from_vec(py, c.sequence))?;
        for (k, v) in c.floats {
            cols.set_item(k, PyArray1::from_vec(py, v))?;
        }
        let texts = PyDict::new(py);
        for (k, v) in c.texts {
            texts.set_item(k, v)?;
        }
        out.set_item(topic, (cols, texts))?;
    }
    Ok((out, truncated))
}
