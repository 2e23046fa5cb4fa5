//! The `ffp` binary: command line and workstation window. Glue only: the renderers, file
//! formats and phantoms live in the library crates.

mod cli;
mod gui;
mod input;
mod output;
mod parse;
mod render;
mod store;

use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Parser;
use serde_json::{Value, json};

use cli::{CineArgs, Cli, Command, InfoArgs, PhantomArgs, RenderArgs};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print in full; a usage error is one line.
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
            ) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            let text = e.render().to_string();
            let first = text
                .lines()
                .next()
                .unwrap_or("bad command line")
                .trim_start_matches("error: ");
            // A value outside a list: name the list on the same line.
            let choices = text
                .lines()
                .map(str::trim)
                .find(|l| l.starts_with("[possible values:"))
                .map(|l| format!(" {l}"))
                .unwrap_or_default();
            eprintln!("ffp: error: {first}{choices} (see ffp --help)");
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("ffp: error: {msg}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Render(a)) => render_cmd(&a),
        Some(Command::Cine(a)) => cine_cmd(&a),
        Some(Command::Info(a)) => info_cmd(&a),
        Some(Command::Phantom(a)) => phantom_cmd(&a),
        Some(Command::Report(a)) => ffp_report::run(&a.options(), &|m| eprintln!("{m}"))
            .map(|s| s.headlines.iter().for_each(|h| println!("{h}")))
            .context("ffp report"),
        Some(Command::View(a)) => gui::run(a.input.as_deref().unwrap_or(ffp_view::Source::DEFAULT)),
        None => gui::run(ffp_view::Source::DEFAULT),
    }
}

fn render_cmd(a: &RenderArgs) -> Result<()> {
    output::check_path(&a.output, ffp_io::OutputKind::Image)?;
    let mut input = input::load(&a.input)?;
    let anatomical = render::anatomical(&mut input, &a.view)?;
    let (rotation, angles) = render::start(&a.view, anatomical.as_ref())?;
    let volume = &input.volume;
    let lattice = render::lattice(volume, &[rotation], &a.view)?;
    let picture = output::picture_options(&a.picture, 100)?;
    output::check_image(&a.output, lattice.size(), &picture)?;
    let cue = render::cue(&a.method, volume)?;
    let (mut renderer, hu) = render::prepare(input.volume, &a.method, &a.view, &input.ct)?;
    let image = renderer.render(&render::view_of(rotation, lattice, &a.view, cue))?;
    let report = a.json.then(|| {
        let mut obj = ffp_engine::json::render(
            &renderer,
            a.method.method.name(),
            &a.input.input,
            Some(angles),
            a.view.depth,
            &image,
        );
        obj.insert("hu".into(), json!({"on": hu.on, "why": hu.why}));
        if let Some(an) = &anatomical {
            obj.insert("view".into(), an.anatomy.json(an.view, &an.rotation));
        }
        obj
    });
    // The writers' errors name the file and what failed.
    let summary = output::write_image(&a.output, lattice.size(), image.data, &picture)?;
    if let Some(mut obj) = report {
        obj.insert("output".into(), json!(a.output.display().to_string()));
        if let Some(w) = summary.window {
            obj.insert(
                "window".into(),
                json!({"center": w.center, "width": w.width}),
            );
        }
        println!("{}", Value::Object(obj));
    }
    Ok(())
}

fn cine_cmd(a: &CineArgs) -> Result<()> {
    if a.frames == 0 || a.frames > 100_000 {
        bail!("--frames {} must be between 1 and 100000", a.frames);
    }
    if !(1..=3).contains(&a.axis) {
        bail!("--axis {} must be 1, 2 or 3", a.axis);
    }
    output::check_path(&a.output, ffp_io::OutputKind::Stack)?;
    let mut input = input::load(&a.input)?;
    let anatomical = render::anatomical(&mut input, &a.view)?;
    let (start, angles0) = render::start(&a.view, anatomical.as_ref())?;
    let volume = &input.volume;
    let step = a.step.unwrap_or(360.0 / a.frames as f64);
    if !step.is_finite() {
        bail!("--step must be finite");
    }
    let rotations = match &anatomical {
        Some(_) => ffp_engine::turntable_about_vertical(&start, step, a.frames),
        None => ffp_engine::turntable(angles0, usize::from(a.axis), step, a.frames)?,
    };
    // One image size for every frame: the size asked for, or one covering the box at every angle.
    let lattice = render::lattice(volume, &rotations, &a.view)?;
    let picture = output::picture_options(&a.picture, a.delay)?;
    output::check_cine(&a.output, lattice.size(), a.frames, &picture)?;
    let cue = render::cue(&a.method, volume)?;
    let (mut renderer, hu) = render::prepare(input.volume, &a.method, &a.view, &input.ct)?;
    let views: Vec<_> = rotations
        .iter()
        .map(|&r| render::view_of(r, lattice, &a.view, cue))
        .collect();
    let bar = input::progress_bar("views");
    let control = ffp_engine::Control::with_progress({
        let bar = bar.clone();
        move |f| bar.set_position((f * 1000.0) as u64)
    });
    let images = renderer.render_all(&views, &control);
    bar.finish_and_clear();
    let images = images?;
    let times: Vec<f64> = images.iter().map(|i| i.report.view_ms).collect();
    let frames: Vec<_> = images.into_iter().map(ffp_engine::Image::into_io).collect();
    ffp_io::write_stack(&a.output, &frames, &picture)?;
    if a.json {
        let mut obj = ffp_engine::json::stack(
            &renderer,
            a.method.method.name(),
            &a.input.input,
            Some(angles0),
            &lattice,
            &times,
            &cue,
        );
        obj.insert("output".into(), json!(a.output.display().to_string()));
        obj.insert("hu".into(), json!({"on": hu.on, "why": hu.why}));
        match &anatomical {
            Some(an) => {
                obj.insert("view".into(), an.anatomy.json(an.view, &an.rotation));
                obj.insert("axis".into(), json!("vertical"));
            }
            None => {
                obj.insert("axis".into(), json!(a.axis));
            }
        }
        obj.insert("step_deg".into(), json!(step));
        println!("{}", Value::Object(obj));
    }
    Ok(())
}

fn info_cmd(a: &InfoArgs) -> Result<()> {
    // An OME-Zarr store's levels come from its metadata alone, printed before the level chosen
    // is read (for the range and NaN count below).
    let zarr = store::describe(&a.input)?;
    if let (Some(z), false) = (&zarr, a.json) {
        store::print(z);
    }
    let input = input::load(&a.input)?;
    let v = &input.volume;
    let st = v.stats();
    let dims = v.dims();
    let volume_bytes = dims.bytes_for::<f32>();
    let spectrum = ffp_fourier::spectrum::estimate_bytes(
        dims.get(),
        &ffp_fourier::Accuracy::default(),
        &input::limits()?,
    );
    // How the array lies in the patient: the storage code of the affine (RAS, LPS, ...).
    let storage = match input.patient_frame() {
        Ok((frame, false)) => Some(frame.code()),
        Ok((_, true)) => None,
        Err(e) => {
            eprintln!("ffp: {e}");
            None
        }
    };
    let mut obj = json!({
        "input": a.input.input,
        "format": input.format,
        "dims": dims.get(),
        "spacing": v.spacing().mm(),
        "dtype": input.dtype,
        "min": if st.min.is_finite() { json!(st.min) } else { Value::Null },
        "max": if st.max.is_finite() { json!(st.max) } else { Value::Null },
        "nan_count": st.nan_count,
        "orientation": input.orientation,
        "storage": storage,
        "ct": {"is_ct": input.ct.is_ct, "why": input.ct.why},
        "notes": input.notes,
        "memory_bytes": {
            "volume": volume_bytes,
            "ffp_spectrum_tol_1e-3_at_most": spectrum,
            "mpr": 0,
        },
    });
    if let (Some(z), Some(map)) = (&zarr, obj.as_object_mut()) {
        map.insert("zarr".into(), store::json(z));
    }
    if a.json {
        println!("{obj}");
    } else {
        let d = dims.get();
        let s = v.spacing().mm();
        println!("input      {}", a.input.input);
        println!("format     {} ({})", input.format, input.dtype);
        println!("dims       {} x {} x {}", d[0], d[1], d[2]);
        println!("spacing    {} x {} x {} mm", s[0], s[1], s[2]);
        if st.min <= st.max {
            println!("range      {} .. {}", st.min, st.max);
        } else {
            println!("range      none (every voxel is NaN)");
        }
        println!("missing    {} NaN voxels", st.nan_count);
        if let Some(o) = input.orientation {
            println!("affine     {o:?}");
        }
        match &storage {
            Some(code) => println!(
                "storage    {code} (array axes 1, 2, 3 point {}); --view shows it in RAS+ order",
                code.chars().map(side_name).collect::<Vec<_>>().join(", ")
            ),
            None => {
                println!("storage    no patient orientation: --view takes the array axes as RAS+");
            }
        }
        println!(
            "ct         {}: {}{}",
            if input.ct.is_ct { "yes" } else { "no" },
            input.ct.why,
            if input.ct.is_ct {
                " (ffp, sum, mean map HU to attenuation; --no-hu keeps HU)"
            } else {
                ""
            }
        );
        for n in &input.notes {
            println!("note       {n}");
        }
        println!(
            "memory     volume {}",
            ffp_core::memory::human_bytes(volume_bytes)
        );
        println!(
            "           ffp spectrum at --tol 1e-3: at most {}",
            ffp_core::memory::human_bytes(spectrum)
        );
    }
    Ok(())
}

/// The patient side of an orientation letter.
fn side_name(letter: char) -> &'static str {
    match letter {
        'R' => "right",
        'L' => "left",
        'A' => "anterior",
        'P' => "posterior",
        'S' => "superior",
        _ => "inferior",
    }
}

fn phantom_cmd(a: &PhantomArgs) -> Result<()> {
    output::check_path(&a.output, ffp_io::OutputKind::Volume)?;
    let phantom = ffp_phantom::Phantom::from_name(&a.name)?;
    let dims = ffp_phantom::spec::parse_size(&a.size)?;
    let spacing = ffp_phantom::spec::parse_spacing(&a.spacing)?;
    output::check_volume(&a.output, dims.get())?;
    let name = a.output.to_string_lossy().to_ascii_lowercase();
    if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        ffp_io::nifti_write::check_spacing(&a.output, spacing.mm())?;
    }
    let volume = phantom.generate_within(dims, spacing, &input::limits()?)?;
    ffp_io::write_volume(&a.output, &volume)?;
    Ok(())
}
