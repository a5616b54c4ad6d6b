//! `fluentpick gp fit`: fit a GP to a CSV file and print hyper-parameters, the log marginal
//! likelihood and predictions as one JSON object (for inspecting data and checking against
//! other GP libraries).

use anyhow::{Context, bail};
use fluentpick_policy::table::Table;
use fluentpick_policy::{Bounds, FitOptions, Gp, Hyper, fit};
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Subcommand)]
pub enum GpCommand {
    /// Fit hyper-parameters by bounded maximum likelihood (columns x* are inputs, y* outputs).
    Fit(FitArgs),
}

#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Training CSV with a header; columns starting with `x` are inputs, with `y` outputs.
    #[arg(long)]
    data: PathBuf,
    /// Query CSV with the same input columns.
    #[arg(long)]
    query: Option<PathBuf>,
    /// Random restarts after the first start.
    #[arg(long, default_value_t = 20)]
    restarts: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Initial (or, with --no-optimize, fixed) signal variance.
    #[arg(long = "sigma-f2", default_value_t = 0.01)]
    sigma_f2: f64,
    /// Initial length-scales, one per input or one for all.
    #[arg(long, value_delimiter = ',')]
    lengthscales: Option<Vec<f64>>,
    /// Initial noise variance.
    #[arg(long, default_value_t = 2.5e-4)]
    noise: f64,
    /// Keep the given hyper-parameters.
    #[arg(long)]
    no_optimize: bool,
    #[arg(long = "sigma-f2-bounds", value_delimiter = ',', num_args = 1)]
    sigma_f2_bounds: Option<Vec<f64>>,
    #[arg(long, value_delimiter = ',', num_args = 1)]
    lengthscale_bounds: Option<Vec<f64>>,
    #[arg(long, value_delimiter = ',', num_args = 1)]
    noise_bounds: Option<Vec<f64>>,
}

pub fn run(cmd: GpCommand) -> anyhow::Result<()> {
    match cmd {
        GpCommand::Fit(args) => {
            let out = fit_cmd(&args)?;
            println!("{}", serde_json::to_string(&out)?);
            Ok(())
        }
    }
}

/// The largest CSV read: far more rows than a GP takes (`fluentpick_policy::gp::MAX_POINTS`),
/// so the fit, not the reader, says how many it takes.
const MAX_CSV_BYTES: u64 = 256 << 20;

fn read_table(path: &std::path::Path) -> anyhow::Result<Table> {
    let text = fluentpick_config::read_text_limited(path, MAX_CSV_BYTES)
        .with_context(|| format!("reading {}", path.display()))?;
    Ok(Table::parse(&path.display().to_string(), &text)?)
}

fn pair(name: &str, v: &Option<Vec<f64>>, default: (f64, f64)) -> anyhow::Result<(f64, f64)> {
    match v.as_deref() {
        None => Ok(default),
        Some([lo, hi]) if *lo > 0.0 && lo <= hi && hi.is_finite() => Ok((*lo, *hi)),
        Some(_) => bail!("--{name} must be LO,HI with 0 < LO <= HI"),
    }
}

fn fit_cmd(a: &FitArgs) -> anyhow::Result<serde_json::Value> {
    let train = read_table(&a.data)?;
    let xcols = train.columns_with_prefix("x");
    let ycols = train.columns_with_prefix("y");
    if xcols.is_empty() || ycols.is_empty() {
        bail!(
            "{}:1: the header needs input columns (x...) and output columns (y...)",
            a.data.display()
        );
    }
    let x = train.matrix(&xcols);
    let y = train.matrix(&ycols);
    let d = xcols.len();
    let lengthscales = match a.lengthscales.as_deref() {
        None => vec![0.1; d],
        Some([l]) => vec![*l; d],
        Some(ls) if ls.len() == d => ls.to_vec(),
        Some(ls) => bail!(
            "--lengthscales has {} values but the data has {d} inputs",
            ls.len()
        ),
    };
    let hyper = Hyper {
        sigma_f2: a.sigma_f2,
        lengthscales,
        noise: a.noise,
    };
    if !hyper.is_valid() {
        bail!("hyper-parameters must be positive and finite");
    }
    let defaults = Bounds::default();
    let bounds = Bounds {
        sigma_f2: pair("sigma-f2-bounds", &a.sigma_f2_bounds, defaults.sigma_f2)?,
        lengthscale: pair(
            "lengthscale-bounds",
            &a.lengthscale_bounds,
            defaults.lengthscale,
        )?,
        noise: pair("noise-bounds", &a.noise_bounds, defaults.noise)?,
    };
    let hyper = if a.no_optimize {
        hyper
    } else {
        fit(
            &x,
            &y,
            &FitOptions {
                bounds,
                restarts: a.restarts,
                seed: a.seed,
                init: hyper,
            },
        )?
        .hyper
    };
    let gp = Gp::new(&x, &y, hyper)?;
    let mut predictions = Vec::new();
    if let Some(qpath) = &a.query {
        let q = read_table(qpath)?;
        let mut qcols = Vec::new();
        for c in xcols.iter().map(|&i| &train.columns[i]) {
            match q.columns.iter().position(|qc| qc == c) {
                Some(i) => qcols.push(i),
                None => bail!(
                    "{}:1: missing input column `{c}` of {}",
                    qpath.display(),
                    a.data.display()
                ),
            }
        }
        let mut ws = gp.workspace();
        let mut p = vec![0.0; d];
        for row in &q.rows {
            for (k, &c) in qcols.iter().enumerate() {
                p[k] = row[c];
            }
            let s = gp.query(&p, &mut ws);
            predictions.push(json!({
                "mean": ws.mean(),
                "variance": s.variance,
                "grad_variance": ws.grad_variance(),
            }));
        }
    }
    let h = gp.hyper();
    Ok(json!({
        "sigma_f2": h.sigma_f2,
        "lengthscales": h.lengthscales,
        "noise": h.noise,
        "log_marginal_likelihood": gp.log_marginal_likelihood(),
        "predictions": predictions,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(dir: &std::path::Path, train: &str, query: Option<&str>) -> FitArgs {
        std::fs::write(dir.join("t.csv"), train).unwrap();
        let query = query.map(|q| {
            std::fs::write(dir.join("q.csv"), q).unwrap();
            dir.join("q.csv")
        });
        FitArgs {
            data: dir.join("t.csv"),
            query,
            restarts: 2,
            seed: 0,
            sigma_f2: 0.01,
            lengthscales: None,
            noise: 2.5e-4,
            no_optimize: false,
            sigma_f2_bounds: None,
            lengthscale_bounds: None,
            noise_bounds: None,
        }
    }

    const TRAIN: &str =
        "x0,x1,y0,y1\n0,0,0.1,0\n0.05,0.02,0.2,0.01\n0.1,0,0.15,0.02\n0.12,0.05,0.05,0\n";

    #[test]
    fn prints_the_specified_fields() {
        let dir = tempfile::tempdir().unwrap();
        let v = fit_cmd(&args(dir.path(), TRAIN, Some("x1,x0\n0.01,0.02\n5,5\n"))).unwrap();
        assert_eq!(v["lengthscales"].as_array().unwrap().len(), 2);
        assert!(
            v["log_marginal_likelihood"].is_f64() && v["sigma_f2"].is_f64() && v["noise"].is_f64()
        );
        let p = v["predictions"].as_array().unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0]["mean"].as_array().unwrap().len(), 2);
        assert_eq!(p[0]["grad_variance"].as_array().unwrap().len(), 2);
        let far = p[1]["variance"].as_f64().unwrap();
        let expect = v["sigma_f2"].as_f64().unwrap() + v["noise"].as_f64().unwrap();
        assert!((far - expect).abs() < 1e-12, "prior variance far away");
        // Fixed hyper-parameters are kept.
        let mut a = args(dir.path(), TRAIN, None);
        a.no_optimize = true;
        a.lengthscales = Some(vec![0.07]);
        let v = fit_cmd(&a).unwrap();
        assert_eq!(v["lengthscales"], json!([0.07, 0.07]));
        assert_eq!(v["sigma_f2"], json!(0.01));
    }

    #[test]
    fn bad_csv_names_file_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        for (train, query, want) in [
            ("x0,y0\n1,2\n3\n", None, "t.csv:3:2"),
            ("x0,y0\n1,abc\n", None, "t.csv:2:2"),
            ("x0,y0\n1,NaN\n", None, "t.csv:2:2"),
            ("x0,y0\n", None, "no data rows"),
            ("x0,y0\n1,2\n", Some("z0\n1\n"), "missing input column `x0`"),
            ("a,b\n1,2\n", None, "input columns"),
        ] {
            let e = fit_cmd(&args(dir.path(), train, query))
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{train:?}: {e}");
        }
    }
}
