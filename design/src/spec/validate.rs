//! The spec's validation, section by section: every field checked against its range and the others before anything is designed.

use super::*;

impl Spec {
    /// Checks every section in the order the spec reads: the name, the plant, the design, the
    /// law, the I/O, the hardware, the workpiece; then the limits against the I/O and the
    /// frequency schedule. The first error found is returned.
    pub fn validate(&self) -> Result<()> {
        self.check_name()?;
        in_range(
            "plant.time_unit_s",
            self.plant.time_unit_s,
            TIME_UNIT_S_RANGE,
            " s",
        )?;
        let plant = self.plant()?;
        let (n, m, r) = (plant.n(), plant.m(), plant.r());
        self.check_sizes_and_disturbance(n, m, r)?;
        self.check_design(n, m, r)?;
        self.check_law(&plant, m)?;
        self.check_io()?;
        self.check_hardware()?;
        self.check_workpiece(n, m)?;
        self.check_limits_against_io()?;
        self.check_frequency_schedule()?;
        Ok(())
    }

    /// `name`: it names the Verilog module.
    fn check_name(&self) -> Result<()> {
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic())
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(field(
                "name",
                format!("must start with a letter and hold only letters, digits, '-' and '_' (it names the Verilog module), got {:?}", self.name),
            ));
        }
        Ok(())
    }

    /// The plant's sizes, and the disturbance's frequencies.
    fn check_sizes_and_disturbance(&self, n: usize, m: usize, r: usize) -> Result<()> {
        // The dense solvers are sized for controllers, not for finite-element models.
        if n > MAX_STATES {
            return Err(field(
                "plant.A",
                format!("{n} states: at most {MAX_STATES} are supported"),
            ));
        }
        if m > MAX_CHANNELS {
            return Err(field(
                "plant.B",
                format!("{m} inputs: at most {MAX_CHANNELS} are supported"),
            ));
        }
        if r > MAX_EXO_STATES {
            return Err(field(
                "disturbance.frequencies_hz",
                format!("{r} exosystem states: at most {MAX_EXO_STATES} are supported"),
            ));
        }
        if self.disturbance.frequencies_hz.is_empty() && !self.disturbance.bias {
            return Err(field(
                "disturbance.frequencies_hz",
                "no disturbance: give at least one frequency or bias = true",
            ));
        }
        for (i, f) in self.disturbance.frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && *f >= MIN_FREQUENCY_HZ) {
                return Err(field(
                    "disturbance.frequencies_hz",
                    format!(
                        "entry {i} must be a frequency of at least {MIN_FREQUENCY_HZ} Hz, got {f}"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `[design]`: the weights, the noise intensities, the given gains' shapes.
    fn check_design(&self, n: usize, m: usize, r: usize) -> Result<()> {
        let d = &self.design;
        in_range("design.epsilon", d.epsilon, WEIGHT_RANGE, "")?;
        in_range("design.sigma", d.sigma, WEIGHT_RANGE, "")?;
        if let Some(w) = &d.observer_process_noise {
            vector_of_len("design.observer_process_noise", w, n + r, true)?;
            entries_in_range("design.observer_process_noise", w, WEIGHT_RANGE, "")?;
        }
        if let Some(v) = &d.observer_measurement_noise {
            vector_of_len("design.observer_measurement_noise", v, m, true)?;
            entries_in_range("design.observer_measurement_noise", v, WEIGHT_RANGE, "")?;
        }
        if let Some(w) = &d.lqr {
            w.validate()?;
        }
        let g = &d.given;
        if d.observer == ObserverKind::Discrete && g.L.is_some() {
            return Err(field(
                "design.observer",
                "\"discrete\" designs its own sampled gain; design.given.L is a continuous-time gain (drop one of the two)",
            ));
        }
        let given: [(&str, &Option<Rows>, usize, usize); 6] = [
            ("design.given.Phi", &g.Phi, n, r),
            ("design.given.Lambda", &g.Lambda, m, r),
            ("design.given.Psi", &g.Psi, n, r),
            ("design.given.F", &g.F, m, n),
            ("design.given.L", &g.L, n + r, m),
            ("design.given.X_I", &g.X_I, n, n),
        ];
        for (name, rows, nr, nc) in given {
            if let Some(rows) = rows {
                matrix(name, rows, Some(nr), Some(nc))?;
            }
        }
        Ok(())
    }

    /// `[law]`: the limits, alpha, gamma, the sample period and t0.
    fn check_law(&self, plant: &Plant, m: usize) -> Result<()> {
        let l = &self.law;
        for (name, limit) in [("law.h_limit", &l.h_limit), ("law.f_limit", &l.f_limit)] {
            vector_of_len(name, limit, m, true)?;
            at_most(name, limit, MAX_VOLTS, "V")?;
        }
        if !(l.alpha > 0.0 && l.alpha < 1.0) {
            return Err(field(
                "law.alpha",
                format!("must lie in (0, 1), got {}", l.alpha),
            ));
        }
        positive("law.gamma", l.gamma)?;
        self.check_sample_period(plant)?;
        let decay = l.gamma * l.sample_period;
        if !(1e-9..=1e3).contains(&decay) {
            return Err(field(
                "law.gamma",
                format!("gamma * law.sample_period = {decay:e}: phi decays by exp(-{decay:e}) per sample; the product must lie in [1e-9, 1e3]"),
            ));
        }
        if !(l.t0.is_finite() && l.t0 >= 0.0) {
            return Err(field(
                "law.t0",
                format!("must be a time >= 0, got {}", l.t0),
            ));
        }
        let t0_samples = (l.t0 / l.sample_period).round();
        if t0_samples > MAX_COUNT {
            return Err(field(
                "law.t0",
                format!("{} time units are {} samples; the hardware's counter holds at most {MAX_COUNT} (32 bits)", num_text(l.t0), num_text(t0_samples)),
            ));
        }
        Ok(())
    }

    /// `[io]`: the converters' widths and full scales, the sensor gain, the DAC offset.
    fn check_io(&self) -> Result<()> {
        let io = &self.io;
        for (name, bits) in [("io.adc_bits", io.adc_bits), ("io.dac_bits", io.dac_bits)] {
            if !(2..=24).contains(&bits) {
                return Err(field(name, format!("must be between 2 and 24, got {bits}")));
            }
        }
        in_range(
            "io.adc_full_scale_v",
            io.adc_full_scale_v,
            FULL_SCALE_V_RANGE,
            " V",
        )?;
        in_range(
            "io.dac_full_scale_v",
            io.dac_full_scale_v,
            FULL_SCALE_V_RANGE,
            " V",
        )?;
        in_range(
            "io.sensor_v_per_mm",
            io.sensor_v_per_mm,
            SENSOR_V_PER_MM_RANGE,
            " V/mm",
        )?;
        if !(io.dac_offset_v.is_finite() && io.dac_offset_v.abs() < io.dac_full_scale_v) {
            return Err(field(
                "io.dac_offset_v",
                format!(
                    "must be a finite voltage inside the DAC range (-{fs}, {fs}) V (io.dac_full_scale_v), got {}",
                    num_text(io.dac_offset_v),
                    fs = num_text(io.dac_full_scale_v)
                ),
            ));
        }
        Ok(())
    }

    /// `[hardware]` (and `[family]`, which the hardware must cover).
    fn check_hardware(&self) -> Result<()> {
        let l = &self.law;
        let hw = &self.hardware;
        in_range("hardware.clock_hz", hw.clock_hz, CLOCK_HZ_RANGE, " Hz")?;
        let clocks = hw.clock_hz * l.sample_period * self.plant.time_unit_s;
        if clocks > MAX_COUNT {
            return Err(field(
                "hardware.clock_hz",
                format!("{clocks:e} clocks per sample ({} Hz for a {} sample period); the hardware's sample counter holds at most {MAX_COUNT} (32 bits)", hw.clock_hz, seconds_text(l.sample_period * self.plant.time_unit_s)),
            ));
        }
        if hw.multipliers == Multipliers::Count(0) {
            return Err(field(
                "hardware.multipliers",
                "must be at least 1 (or \"all\")",
            ));
        }
        for (name, bits) in [
            ("hardware.multiplier_a_bits", hw.multiplier_a_bits),
            ("hardware.multiplier_b_bits", hw.multiplier_b_bits),
        ] {
            if !(8..=64).contains(&bits) {
                return Err(field(name, format!("must be between 8 and 64, got {bits}")));
            }
        }
        if !(1..=8).contains(&hw.multiplier_latency) {
            return Err(field(
                "hardware.multiplier_latency",
                format!("must be between 1 and 8, got {}", hw.multiplier_latency),
            ));
        }
        in_range(
            "hardware.output_error_lsb",
            hw.output_error_lsb,
            (1e-6, 1e6),
            " LSB",
        )?;
        in_range(
            "hardware.coefficient_eig_tolerance",
            hw.coefficient_eig_tolerance,
            (1e-6, 1e3),
            "",
        )?;
        if let Some(family) = &self.family {
            family.frequency_sets(self.disturbance.frequencies_hz.len())?;
        }
        super::self_tuning::validate(self)?;
        if matches!(
            hw.realization,
            Realization::Modal | Realization::ScaledModal
        ) && self.coefficient_bank().is_run_time()
        {
            return Err(field(
                "hardware.realization",
                "modal coordinates need hardware.coefficient_bank = \"constants\": a run-time bank keeps the observer state across a commit, and every design has its own modal basis (use \"design\" or \"auto\")",
            ));
        }
        Ok(())
    }

    /// `[workpiece]`: the amplitude, the clicks, the offsets and the mismatch.
    fn check_workpiece(&self, n: usize, m: usize) -> Result<()> {
        let l = &self.law;
        let wp = &self.workpiece;
        in_range("workpiece.amplitude", wp.amplitude, (0.0, MAX_VOLTS), " V")?;
        for (i, c) in wp.clicks.iter().enumerate() {
            let name = format!("workpiece.clicks[{i}].state");
            vector_of_len(&name, &c.state, n, false)?;
            at_most(&name, &c.state, MAX_MATRIX_ENTRY, "")?;
            scenario_time(&format!("workpiece.clicks[{i}].at_s"), c.at_s)?;
        }
        for (i, o) in wp.offsets.iter().enumerate() {
            let name = format!("workpiece.offsets[{i}].mm");
            vector_of_len(&name, &o.mm, m, false)?;
            at_most(&name, &o.mm, MAX_MM, "mm")?;
            scenario_time(&format!("workpiece.offsets[{i}].at_s"), o.at_s)?;
        }
        if let Some(mm) = &wp.mismatch {
            let a = matrix("workpiece.mismatch.A", &mm.A, Some(n), Some(n))?;
            matrix("workpiece.mismatch.B", &mm.B, Some(n), Some(m))?;
            check_growth("workpiece.mismatch.A", &a, l.sample_period)?;
        }
        Ok(())
    }

    /// Every limit against the I/O it drives: the law's limits on u must be voltages the DAC can
    /// put out on both sides of its offset, and the workpiece's output offsets displacements the
    /// ADC can read.
    fn check_limits_against_io(&self) -> Result<()> {
        let io = &self.io;
        let headroom = io.dac_full_scale_v - io.dac_offset_v.abs();
        for (name, limit) in [
            ("law.h_limit", &self.law.h_limit),
            ("law.f_limit", &self.law.f_limit),
        ] {
            if let Some(i) = limit.iter().position(|v| *v > headroom) {
                return Err(field(
                    name,
                    format!(
                        "entry {i} = {} V is beyond what the DAC puts out around its offset: io.dac_full_scale_v {} V less |io.dac_offset_v| {} V leaves +/-{} V for u",
                        num_text(limit[i]),
                        num_text(io.dac_full_scale_v),
                        num_text(io.dac_offset_v.abs()),
                        num_text(headroom)
                    ),
                ));
            }
        }
        let readable_mm = io.adc_full_scale_v / io.sensor_v_per_mm;
        for (k, o) in self.workpiece.offsets.iter().enumerate() {
            if let Some(i) = o.mm.iter().position(|v| v.abs() > readable_mm) {
                return Err(field(
                    &format!("workpiece.offsets[{k}].mm"),
                    format!(
                        "entry {i} = {} mm is beyond what the ADC reads: io.adc_full_scale_v {} V / io.sensor_v_per_mm {} V/mm = +/-{} mm",
                        num_text(o.mm[i]),
                        num_text(io.adc_full_scale_v),
                        num_text(io.sensor_v_per_mm),
                        num_text(readable_mm)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `workpiece.frequency_schedule`: times in [0, MAX_SCENARIO_S] s, the first 0, each at least
    /// one sample after the one before; frequencies as `disturbance.frequencies_hz` must be (at
    /// least MIN_FREQUENCY_HZ, below Nyquist); only for a disturbance of exactly one frequency.
    fn check_frequency_schedule(&self) -> Result<()> {
        const NAME: &str = "workpiece.frequency_schedule";
        let schedule = &self.workpiece.frequency_schedule;
        if schedule.is_empty() {
            return Ok(());
        }
        let count = self.disturbance.frequencies_hz.len();
        if count != 1 {
            return Err(field(
                NAME,
                format!("a schedule steps one frequency, but disturbance.frequencies_hz has {count}: give exactly one"),
            ));
        }
        if schedule.len() > MAX_SCHEDULE_ENTRIES {
            return Err(field(
                NAME,
                format!("{} entries: at most {MAX_SCHEDULE_ENTRIES}", schedule.len()),
            ));
        }
        let ts_s = self.law.sample_period * self.plant.time_unit_s;
        let nyquist = 0.5 / ts_s;
        let mut previous: Option<f64> = None;
        for (i, &[t, hz]) in schedule.iter().enumerate() {
            if !(t.is_finite() && (0.0..=MAX_SCENARIO_S).contains(&t)) {
                return Err(field(
                    NAME,
                    format!(
                        "entry {i}: the time must be in [0, {MAX_SCENARIO_S}] s (the longest simulation), got {}",
                        num_text(t)
                    ),
                ));
            }
            match previous {
                None if t != 0.0 => {
                    return Err(field(
                        NAME,
                        format!(
                            "entry 0: the first time must be 0 s (the frequency from the start), got {}",
                            num_text(t)
                        ),
                    ));
                }
                Some(p) if t <= p => {
                    return Err(field(
                        NAME,
                        format!(
                            "entry {i}: the times must increase strictly, but {} s follows {} s",
                            num_text(t),
                            num_text(p)
                        ),
                    ));
                }
                Some(p) if (t / ts_s).round() <= (p / ts_s).round() => {
                    return Err(field(
                        NAME,
                        format!(
                            "entry {i}: {} s falls on the same sample as {} s (sample period {}): entries must be at least one sample apart",
                            num_text(t),
                            num_text(p),
                            seconds_text(ts_s)
                        ),
                    ));
                }
                _ => {}
            }
            if !(hz.is_finite() && hz >= MIN_FREQUENCY_HZ) {
                return Err(field(
                    NAME,
                    format!(
                        "entry {i}: the frequency must be at least {MIN_FREQUENCY_HZ} Hz, got {}",
                        num_text(hz)
                    ),
                ));
            }
            if hz >= nyquist {
                return Err(field(
                    NAME,
                    format!(
                        "entry {i}: {} Hz is not below the Nyquist frequency {} of the sample period",
                        num_text(hz),
                        hertz_text(nyquist)
                    ),
                ));
            }
            previous = Some(t);
        }
        Ok(())
    }

    /// The sample period: within the supported range in seconds, below Nyquist, not absurdly
    /// fast against the plant and the disturbance (the unit trap), not so slow that a mode overflows.
    fn check_sample_period(&self, plant: &Plant) -> Result<()> {
        let sp = self.law.sample_period;
        positive("law.sample_period", sp)?;
        let tu = self.plant.time_unit_s;
        let ts_s = sp * tu;
        let f_max = self
            .disturbance
            .frequencies_hz
            .iter()
            .copied()
            .fold(0.0, f64::max);
        // Radians per time unit of the fastest plant mode or disturbance.
        let fastest = eigenvalues(&plant.A)
            .iter()
            .map(|e| e.norm())
            .fold(2.0 * std::f64::consts::PI * f_max * tu, f64::max);
        let acceptable = |sp: f64| {
            let ts_s = sp * tu;
            sample_period_in_range(ts_s)
                && f_max < 0.5 / ts_s
                && !(fastest > 0.0 && 1.0 / (fastest * sp) > MAX_SAMPLES_PER_RADIAN)
                && check_growth("plant.A", &plant.A, sp).is_ok()
        };
        // Seconds written where time units are meant: the number itself, read as seconds.
        let mut suggestion = String::new();
        let hint = if tu != 1.0 {
            let guess = sp / tu;
            let unit = format!(
                "; law.sample_period is in units of plant.time_unit_s ({}): {} time units = {}",
                seconds_text(tu),
                num_text(sp),
                seconds_text(ts_s)
            );
            if acceptable(guess) {
                suggestion = format!(
                    "; did you mean {} (= {}) time units?",
                    num_text(guess),
                    seconds_text(sp)
                );
                format!(
                    "{unit}; did you mean {} (= {})?",
                    num_text(guess),
                    seconds_text(sp)
                )
            } else {
                unit
            }
        } else {
            String::new()
        };
        let (lo, hi) = SAMPLE_PERIOD_S_RANGE;
        if !sample_period_in_range(ts_s) {
            return Err(field(
                "law.sample_period",
                format!(
                    "the sample period {} ({} sampling) is outside the supported [{}, {}]{hint}",
                    seconds_text(ts_s),
                    hertz_text(1.0 / ts_s),
                    seconds_text(lo),
                    seconds_text(hi)
                ),
            ));
        }
        let nyquist = 0.5 / ts_s;
        for (i, f) in self.disturbance.frequencies_hz.iter().enumerate() {
            if *f >= nyquist {
                return Err(field(
                    "disturbance.frequencies_hz",
                    format!("entry {i} ({f} Hz) is not below the Nyquist frequency {nyquist} Hz of the sample period"),
                ));
            }
        }
        if fastest > 0.0 {
            let per_radian = 1.0 / (fastest * sp);
            if per_radian > MAX_SAMPLES_PER_RADIAN {
                return Err(field(
                    "law.sample_period",
                    format!(
                        "the sample period {} ({} sampling) takes {per_radian:.0} samples per radian of the fastest plant mode or disturbance ({} rad per time unit), more than {MAX_SAMPLES_PER_RADIAN}: every discrete pole sits next to 1 and no range can be proven{hint}",
                        seconds_text(ts_s),
                        hertz_text(1.0 / ts_s),
                        num_text(fastest),
                    ),
                ));
            }
        }
        check_growth("plant.A", &plant.A, sp).map_err(|e| match e {
            DesignError::Field { field, reason } => DesignError::Field {
                field,
                reason: format!("{reason}{suggestion}"),
            },
            other => other,
        })
    }
}

/// The sample period in seconds within SAMPLE_PERIOD_S_RANGE (tolerant of the rounding in
/// sample_period * time_unit_s, so that 0.01 * 1e-3 counts as 10 us).
fn sample_period_in_range(ts_s: f64) -> bool {
    let (lo, hi) = SAMPLE_PERIOD_S_RANGE;
    ts_s >= lo * (1.0 - 1e-9) && ts_s <= hi * (1.0 + 1e-9)
}

/// Every entry at most `max` in magnitude (the entries are known to be finite).
fn at_most(name: &str, v: &[f64], max: f64, unit: &str) -> Result<()> {
    match v.iter().position(|x| x.abs() > max) {
        Some(i) => Err(field(
            name,
            format!(
                "entry {i} = {:e}{} is beyond the supported magnitude {max:e}{}",
                v[i],
                if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                },
                if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                },
            ),
        )),
        None => Ok(()),
    }
}

/// A time of the workpiece scenario: finite, in [0, MAX_SCENARIO_S] s.
fn scenario_time(name: &str, t: f64) -> Result<()> {
    if t.is_finite() && (0.0..=MAX_SCENARIO_S).contains(&t) {
        Ok(())
    } else {
        Err(field(
            name,
            format!(
                "must be a time in [0, {MAX_SCENARIO_S}] s (the longest simulation), got {}",
                num_text(t)
            ),
        ))
    }
}

/// No mode of `a` may grow by more than e^MAX_GROWTH_PER_SAMPLE over one sample.
fn check_growth(name: &str, a: &Mat, sample_period: f64) -> Result<()> {
    let growth = eigenvalues(a)
        .iter()
        .map(|e| e.re)
        .fold(f64::NEG_INFINITY, f64::max)
        * sample_period;
    if growth > MAX_GROWTH_PER_SAMPLE {
        return Err(field(
            name,
            format!("a mode grows by e^{growth:.1} over one sample (law.sample_period = {sample_period} time units); at most e^{MAX_GROWTH_PER_SAMPLE} can be discretised: sample faster"),
        ));
    }
    Ok(())
}

pub(super) fn annotate_r(e: DesignError, r: usize) -> DesignError {
    match e {
        DesignError::Field { field, reason } => DesignError::Field {
            field,
            reason: format!("{reason} (the disturbance section gives r = {r} exosystem states)"),
        },
        other => other,
    }
}
