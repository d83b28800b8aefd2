//! Editable fields: declared once, per step, and read, stepped and set through that one
//! declaration.
//!
//! A step's file (`finger.rs`, `experiment.rs`, …) declares its fields as a list of
//! [`FieldDef`]s: the identity ([`FieldId`], a stable key), the label, and an [`Editor`] —
//! a number (typed value `f64` with a getter, a setter, [`Bounds`], a [`Stepping`] for ←/→
//! and the shown precision and unit), a choice (an index into its options), a toggle or a
//! button. This module turns declarations into the rows the front ends show ([`Field`]),
//! applies ←/→ as one typed step (`get` → step → clamp → `set`, no text round trip), parses
//! typed text against the declaration, and runs Enter. Adding a field is one entry in its
//! step's list (and, for a new identity, one constant beside it).
//!
//! Values keep the units of the core types: finger fields in the definition's simulation
//! units (SoMo's, world scale X; see README "Fingers"), PRBS levels in actuation units and
//! times in s, PID gains of the parallel form. A value that does not parse, is out of its
//! bounds, or that the core rejects is never applied: the setter's [`AppError`] names the
//! field by its label and says what the field takes ("hold: `abc` is not a number; give a
//! number > 0"). Typing opens a prompt with the old value selected, so the first typed
//! character replaces it ([`super::Prompt::preselected`]). A number may take typed text of
//! its own besides one number ([`Number::text`]: the finger's per-joint lists).

use super::{App, AppError, Level, Prompt, PromptTarget, Step};

/// Identifies one editable field or button: a stable key, unique across steps. Each step's
/// file declares its own as associated constants (`FieldId::KP`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FieldId(&'static str);

impl FieldId {
    /// A field identity with this key.
    pub const fn new(key: &'static str) -> Self {
        Self(key)
    }

    /// The key.
    pub const fn key(self) -> &'static str {
        self.0
    }
}

/// How a field is edited (what the front ends draw).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// A number: ←/→ steps, Enter types a value.
    Number,
    /// One of several values: ←/→ or Enter cycle.
    Choice,
    /// On/off: ←/→ or Enter flip.
    Toggle,
    /// An action run by Enter.
    Button,
}

/// One row of a step's field list, as shown.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Which field.
    pub id: FieldId,
    /// Label.
    pub label: &'static str,
    /// Value as shown (fixed precision, units; "—" when the field does not apply now).
    pub value: String,
    /// Value as typed text (full precision) for editing.
    pub raw: String,
    /// How it is edited.
    pub kind: FieldKind,
}

/// The values a number field takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest value.
    pub min: f64,
    /// The smallest value itself is excluded (a number > min).
    pub min_exclusive: bool,
    /// Largest value.
    pub max: f64,
    /// Whole numbers only.
    pub whole: bool,
}

impl Bounds {
    /// Any finite number.
    pub const ANY: Bounds = Bounds {
        min: f64::NEG_INFINITY,
        min_exclusive: false,
        max: f64::INFINITY,
        whole: false,
    };

    /// Numbers ≥ `min`.
    pub const fn at_least(min: f64) -> Self {
        Bounds { min, ..Self::ANY }
    }

    /// Numbers > `min`.
    pub const fn above(min: f64) -> Self {
        Bounds {
            min,
            min_exclusive: true,
            ..Self::ANY
        }
    }

    /// Numbers in [min, max].
    pub const fn within(min: f64, max: f64) -> Self {
        Bounds {
            min,
            max,
            ..Self::ANY
        }
    }

    /// Whole numbers in [min, max].
    pub const fn whole(min: f64, max: f64) -> Self {
        Bounds {
            min,
            max,
            whole: true,
            min_exclusive: false,
        }
    }

    /// `v` is one of the values.
    pub fn admits(&self, v: f64) -> bool {
        let above_min = if self.min_exclusive {
            v > self.min
        } else {
            v >= self.min
        };
        above_min && v <= self.max && (!self.whole || v.fract() == 0.0)
    }

    /// "a whole number ≥ 1", "a number in [0.1, 1]", "a number > 0", …
    pub fn describe(&self) -> String {
        let what = if self.whole {
            "a whole number"
        } else {
            "a number"
        };
        let op = if self.min_exclusive { ">" } else { "≥" };
        match (self.min.is_finite(), self.max.is_finite()) {
            (true, true) if !self.min_exclusive => {
                format!("{what} in [{}, {}]", self.min, self.max)
            }
            (true, true) => format!("{what} {op} {} and ≤ {}", self.min, self.max),
            (true, false) => format!("{what} {op} {}", self.min),
            (false, true) => format!("{what} ≤ {}", self.max),
            (false, false) => what.to_string(),
        }
    }

    /// The nearest admitted value to `v` (for ←/→; an excluded minimum is not reached).
    fn clamp(&self, v: f64, from: f64) -> f64 {
        let v = if self.whole { v.round() } else { v };
        if v > self.max {
            self.max
        } else if v < self.min || (self.min_exclusive && v <= self.min) {
            if self.min_exclusive { from } else { self.min }
        } else {
            v
        }
    }
}

/// What a button (or a choice's Enter) runs.
pub type Run = fn(&mut App) -> Result<(), AppError>;

/// Stores a number field's typed text itself (see [`Number::text`]).
pub type SetText = fn(&mut App, &str) -> Result<(), AppError>;

/// What one ←/→ press does to a number.
#[derive(Debug, Clone, Copy)]
pub enum Stepping {
    /// ±`fine`, or ±`coarse` with Shift.
    Linear {
        /// Fine step.
        fine: f64,
        /// Coarse step.
        coarse: f64,
    },
    /// ±1 % (fine) or ±10 % (coarse) of the value; from zero ±`from_zero` (×10 coarse).
    Relative {
        /// Step from zero.
        from_zero: f64,
    },
    /// ±the app's value (fine) or 10× that (coarse): e.g. the sample time.
    Of(fn(&App) -> f64),
}

impl Stepping {
    fn next(&self, app: &App, v: f64, dir: f64, coarse: bool) -> f64 {
        let big = if coarse { 10.0 } else { 1.0 };
        match *self {
            Stepping::Linear { fine, coarse: c } => v + dir * if coarse { c } else { fine },
            Stepping::Relative { from_zero } => {
                let d = if v == 0.0 {
                    from_zero * big
                } else {
                    v.abs() * if coarse { 0.1 } else { 0.01 }
                };
                v + dir * d
            }
            Stepping::Of(step) => v + dir * step(app) * big,
        }
    }
}

/// A number field.
#[derive(Debug, Clone, Copy)]
pub struct Number {
    /// The value; `None` when the field does not apply now (shown "—").
    pub get: fn(&App) -> Option<f64>,
    /// Store a value within the bounds (the core may still refuse it).
    pub set: fn(&mut App, f64) -> Result<(), AppError>,
    /// Values the field takes.
    pub bounds: Bounds,
    /// ←/→.
    pub stepping: Stepping,
    /// Stepped values are rounded to a multiple of this (0: not rounded), so repeated
    /// steps collect no rounding noise.
    pub quantum: f64,
    /// Decimals shown.
    pub prec: usize,
    /// Unit shown after the value ("" for none).
    pub unit: &'static str,
    /// Why the field does not apply now (`None`: it does).
    pub inactive: fn(&App) -> Option<String>,
    /// Typed text is parsed and stored by this instead of as one number within the bounds
    /// (the finger's per-joint values: one number or a list); `None`: one number.
    pub text: Option<SetText>,
    /// The text the typing prompt opens with (`None`: the value at full precision).
    pub raw: Option<fn(&App) -> Option<String>>,
}

impl Number {
    /// A number with these accessors: any finite value, ±1/±10 steps, 2 decimals, no unit,
    /// always active. Adjust with the builder methods.
    pub const fn new(
        get: fn(&App) -> Option<f64>,
        set: fn(&mut App, f64) -> Result<(), AppError>,
    ) -> Self {
        Self {
            get,
            set,
            bounds: Bounds::ANY,
            stepping: Stepping::Linear {
                fine: 1.0,
                coarse: 10.0,
            },
            quantum: 0.0,
            prec: 2,
            unit: "",
            inactive: always_applies,
            text: None,
            raw: None,
        }
    }

    /// Typed text is stored by `set_text` (which checks it itself), and the prompt opens
    /// with `raw`'s text.
    pub const fn text(mut self, set_text: SetText, raw: fn(&App) -> Option<String>) -> Self {
        self.text = Some(set_text);
        self.raw = Some(raw);
        self
    }

    /// Values the field takes.
    pub const fn bounds(mut self, b: Bounds) -> Self {
        self.bounds = b;
        self
    }

    /// ±fine / ±coarse per press.
    pub const fn linear(mut self, fine: f64, coarse: f64) -> Self {
        self.stepping = Stepping::Linear { fine, coarse };
        self
    }

    /// ±1 % / ±10 % per press, ±`from_zero` from zero.
    pub const fn relative(mut self, from_zero: f64) -> Self {
        self.stepping = Stepping::Relative { from_zero };
        self
    }

    /// ±`step(app)` / ±10·`step(app)` per press.
    pub const fn step_of(mut self, step: fn(&App) -> f64) -> Self {
        self.stepping = Stepping::Of(step);
        self
    }

    /// Stepped values rounded to multiples of `q`.
    pub const fn quantum(mut self, q: f64) -> Self {
        self.quantum = q;
        self
    }

    /// Decimals shown.
    pub const fn prec(mut self, prec: usize) -> Self {
        self.prec = prec;
        self
    }

    /// Unit shown.
    pub const fn unit(mut self, unit: &'static str) -> Self {
        self.unit = unit;
        self
    }

    /// Why the field does not apply now.
    pub const fn inactive(mut self, why: fn(&App) -> Option<String>) -> Self {
        self.inactive = why;
        self
    }
}

fn always_applies(_: &App) -> Option<String> {
    None
}

/// A choice: an index into its options.
#[derive(Debug, Clone, Copy)]
pub struct Choice {
    /// The options' names, in cycling order.
    pub options: fn(&App) -> Vec<String>,
    /// Index of the current option.
    pub get: fn(&App) -> usize,
    /// Choose option `i`.
    pub set: fn(&mut App, usize) -> Result<(), AppError>,
    /// Other names typed text may use: (name, option index).
    pub aliases: &'static [(&'static str, usize)],
    /// Enter runs this instead of cycling (the tuning rule: Enter applies it).
    pub on_enter: Option<Run>,
}

impl Choice {
    /// A choice over `options`.
    pub const fn new(
        options: fn(&App) -> Vec<String>,
        get: fn(&App) -> usize,
        set: fn(&mut App, usize) -> Result<(), AppError>,
    ) -> Self {
        Self {
            options,
            get,
            set,
            aliases: &[],
            on_enter: None,
        }
    }

    /// Other names typed text may use.
    pub const fn aliases(mut self, aliases: &'static [(&'static str, usize)]) -> Self {
        self.aliases = aliases;
        self
    }

    /// What Enter does instead of cycling.
    pub const fn on_enter(mut self, run: Run) -> Self {
        self.on_enter = Some(run);
        self
    }
}

/// The names of a fixed list of options, for [`Choice::options`].
pub fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| (*s).to_string()).collect()
}

/// An on/off toggle.
#[derive(Debug, Clone, Copy)]
pub struct Toggle {
    /// On?
    pub get: fn(&App) -> bool,
    /// Turn on or off.
    pub set: fn(&mut App, bool) -> Result<(), AppError>,
}

/// How a field is edited, with its accessors.
#[derive(Debug, Clone, Copy)]
pub enum Editor {
    /// A number.
    Number(Number),
    /// One of several options.
    Choice(Choice),
    /// On/off.
    Toggle(Toggle),
    /// An action run by Enter.
    Button(Run),
}

/// One field, declared once.
#[derive(Debug, Clone, Copy)]
pub struct FieldDef {
    /// Identity.
    pub id: FieldId,
    /// Label as shown (and as error messages name the field).
    pub label: &'static str,
    /// A label that depends on the app (replaces `label` when set).
    pub label_of: Option<fn(&App) -> &'static str>,
    /// Shown only when this holds (`None`: always).
    pub visible: Option<fn(&App) -> bool>,
    /// How it is edited.
    pub editor: Editor,
}

impl FieldDef {
    /// A number field.
    pub const fn number(id: FieldId, label: &'static str, n: Number) -> Self {
        Self::of(id, label, Editor::Number(n))
    }

    /// A choice.
    pub const fn choice(id: FieldId, label: &'static str, c: Choice) -> Self {
        Self::of(id, label, Editor::Choice(c))
    }

    /// A toggle.
    pub const fn toggle(
        id: FieldId,
        label: &'static str,
        get: fn(&App) -> bool,
        set: fn(&mut App, bool) -> Result<(), AppError>,
    ) -> Self {
        Self::of(id, label, Editor::Toggle(Toggle { get, set }))
    }

    /// A button.
    pub const fn button(id: FieldId, label: &'static str, run: Run) -> Self {
        Self::of(id, label, Editor::Button(run))
    }

    const fn of(id: FieldId, label: &'static str, editor: Editor) -> Self {
        Self {
            id,
            label,
            label_of: None,
            visible: None,
            editor,
        }
    }

    /// The label depends on the app.
    pub const fn label_of(mut self, f: fn(&App) -> &'static str) -> Self {
        self.label_of = Some(f);
        self
    }

    /// Shown only when `f` holds.
    pub const fn visible_if(mut self, f: fn(&App) -> bool) -> Self {
        self.visible = Some(f);
        self
    }

    /// The label as shown now.
    pub fn label(&self, app: &App) -> &'static str {
        self.label_of.map_or(self.label, |f| f(app))
    }

    fn kind(&self) -> FieldKind {
        match self.editor {
            Editor::Number(_) => FieldKind::Number,
            Editor::Choice(_) => FieldKind::Choice,
            Editor::Toggle(_) => FieldKind::Toggle,
            Editor::Button(_) => FieldKind::Button,
        }
    }

    /// The row as shown now.
    pub fn row(&self, app: &App) -> Field {
        let label = self.label(app);
        let (value, raw) = match &self.editor {
            Editor::Number(n) => match (n.get)(app) {
                Some(v) => {
                    let p = n.prec;
                    let shown = if n.unit.is_empty() {
                        format!("{v:.p$}")
                    } else {
                        format!("{v:.p$} {}", n.unit)
                    };
                    let raw = n.raw.and_then(|f| f(app)).unwrap_or_else(|| format!("{v}"));
                    (shown, raw)
                }
                None => ("—".into(), String::new()),
            },
            Editor::Choice(c) => {
                let v = (c.options)(app)
                    .into_iter()
                    .nth((c.get)(app))
                    .unwrap_or_default();
                (v.clone(), v)
            }
            Editor::Toggle(t) => {
                let v = if (t.get)(app) { "on" } else { "off" };
                (v.into(), v.into())
            }
            Editor::Button(_) => (String::new(), String::new()),
        };
        Field {
            id: self.id,
            label,
            value,
            raw,
            kind: self.kind(),
        }
    }
}

/// The declared fields of `step`, in display order (visible or not).
fn declared(step: Step) -> &'static [FieldDef] {
    match step {
        Step::Finger => super::finger::FIELDS,
        Step::Experiment => super::experiment::FIELDS,
        Step::Identify => super::identify::FIELDS,
        Step::Validate => super::validate::FIELDS,
        Step::Tune => super::tune::FIELDS,
        Step::Verify => super::verify::FIELDS,
        Step::Simulate => super::simulate::FIELDS,
        Step::Report => super::report::FIELDS,
    }
}

/// The declaration of `id`.
pub fn field_def(id: FieldId) -> Option<&'static FieldDef> {
    Step::ALL
        .iter()
        .flat_map(|s| declared(*s))
        .find(|d| d.id == id)
}

/// One number, within `bounds`; the refusal says what the field takes.
fn parse_number(text: &str, bounds: &Bounds) -> Result<f64, AppError> {
    let t = text.trim();
    let allowed = if *bounds == Bounds::ANY {
        String::new()
    } else {
        format!("; give {}", bounds.describe())
    };
    if t.is_empty() {
        return Err(AppError::rejected(format!("no value given{allowed}")));
    }
    let v: f64 = t
        .parse()
        .map_err(|_| AppError::rejected(format!("`{t}` is not a number{allowed}")))?;
    if !v.is_finite() {
        return Err(AppError::rejected(format!(
            "`{t}` is not a finite number{allowed}"
        )));
    }
    if !bounds.admits(v) {
        return Err(AppError::rejected(format!(
            "expected {}, found {t}",
            bounds.describe()
        )));
    }
    Ok(v)
}

fn parse_on_off(text: &str) -> Result<bool, AppError> {
    match text.trim() {
        "on" | "true" | "yes" => Ok(true),
        "off" | "false" | "no" => Ok(false),
        _ => Err(AppError::rejected(format!(
            "expected on or off, found `{text}`"
        ))),
    }
}

impl App {
    /// The visible declarations of `step`, in display order.
    pub fn field_defs(&self, step: Step) -> impl Iterator<Item = &'static FieldDef> + '_ {
        declared(step)
            .iter()
            .filter(move |d| d.visible.is_none_or(|v| v(self)))
    }

    /// The fields of `step`, in display order.
    pub fn fields(&self, step: Step) -> Vec<Field> {
        self.field_defs(step).map(|d| d.row(self)).collect()
    }

    /// Number of visible fields of `step` (the first table row's index in its list).
    pub fn field_count(&self, step: Step) -> usize {
        self.field_defs(step).count()
    }

    /// Length of the selectable list of `step` (fields plus table rows).
    pub fn list_len(&self, step: Step) -> usize {
        let rows = match step {
            Step::Identify => self
                .session
                .identification
                .order_table
                .as_ref()
                .map_or(0, |t| t.rows.len()),
            Step::Verify => self.candidate_count(),
            Step::Simulate => self.sim.sweep.len(),
            _ => 0,
        };
        self.field_count(step) + rows
    }

    fn selected_def(&self) -> Option<&'static FieldDef> {
        self.field_defs(self.step)
            .nth(self.selected[self.step.index()])
    }

    /// The selected field of the current step.
    pub fn selected_field(&self) -> Option<Field> {
        self.selected_def().map(|d| d.row(self))
    }

    /// Why the number field `id` cannot be edited now (None: it can): N without the
    /// filtered derivative, u min / u max without output limits, Tt without back-calculation.
    pub fn inactive_reason(&self, id: FieldId) -> Option<String> {
        match field_def(id)?.editor {
            Editor::Number(n) => (n.inactive)(self),
            _ => None,
        }
    }

    /// Apply one ←/→ step to a field: one typed step of its value, clamped to its bounds.
    pub(crate) fn adjust(&mut self, id: FieldId, dir: i32, coarse: bool) {
        let Some(def) = field_def(id) else {
            return;
        };
        let label = def.label(self);
        let dir = dir.signum();
        let r = match def.editor {
            Editor::Number(n) => match (n.get)(self) {
                None => Err(AppError::rejected(
                    (n.inactive)(self).unwrap_or_else(|| format!("{label} does not apply now")),
                )),
                Some(cur) => {
                    let mut v = n.stepping.next(self, cur, dir as f64, coarse);
                    if n.quantum > 0.0 {
                        v = (v / n.quantum).round() * n.quantum;
                    }
                    let v = n.bounds.clamp(v, cur);
                    if v == cur {
                        Ok(())
                    } else {
                        (n.set)(self, v).map_err(|e| e.for_field(label))
                    }
                }
            },
            Editor::Choice(c) => {
                let len = (c.options)(self).len().max(1) as i64;
                let i = ((c.get)(self) as i64 + dir as i64).rem_euclid(len) as usize;
                (c.set)(self, i).map_err(|e| e.for_field(label))
            }
            Editor::Toggle(t) => {
                let on = !(t.get)(self);
                (t.set)(self, on).map_err(|e| e.for_field(label))
            }
            Editor::Button(_) => Ok(()),
        };
        if let Err(e) = r {
            self.say(Level::Error, e.to_string());
        }
    }

    /// Set a field from text; invalid values are rejected with a message naming the field.
    pub fn set_field(&mut self, id: FieldId, text: &str) -> Result<(), AppError> {
        let Some(def) = field_def(id) else {
            return Err(AppError::rejected(format!("no field `{}`", id.key())));
        };
        let label = def.label(self);
        let r = match def.editor {
            Editor::Number(n) => {
                if let Some(why) = (n.inactive)(self) {
                    return Err(AppError::Rejected(why));
                }
                match n.text {
                    Some(set_text) => set_text(self, text),
                    None => parse_number(text, &n.bounds).and_then(|v| (n.set)(self, v)),
                }
            }
            Editor::Choice(c) => {
                let t = text.trim();
                let options = (c.options)(self);
                let i = options
                    .iter()
                    .position(|o| o == t)
                    .or_else(|| c.aliases.iter().find(|(a, _)| *a == t).map(|(_, i)| *i));
                match i {
                    Some(i) => (c.set)(self, i),
                    None => Err(AppError::rejected(format!(
                        "expected one of {}, found `{t}`",
                        options.join(", ")
                    ))),
                }
            }
            Editor::Toggle(t) => parse_on_off(text).and_then(|on| (t.set)(self, on)),
            Editor::Button(_) => Err(AppError::rejected("a button cannot be typed")),
        };
        r.map_err(|e| e.for_field(label))
    }

    /// Open the typing prompt on the number field `def` (refused with the reason when it
    /// does not apply now).
    fn edit(&mut self, def: &'static FieldDef) {
        if let Some(msg) = self.inactive_reason(def.id) {
            self.say(Level::Error, msg);
            return;
        }
        let row = def.row(self);
        self.prompt = Some(Prompt::preselected(
            PromptTarget::Field(def.id),
            format!("{} =", row.label),
            row.raw,
        ));
    }

    /// Start typing a value for the selected field (numbers only).
    pub(crate) fn edit_selected(&mut self) {
        if let Some(d) = self.selected_def()
            && matches!(d.editor, Editor::Number(_))
        {
            self.edit(d);
        }
    }

    /// Enter on the selected row: a table row of Identify or Verify chooses it; a number
    /// opens the prompt, a choice cycles (or runs its Enter action), a toggle flips, a button
    /// runs.
    pub(crate) fn activate(&mut self) {
        let start = self.field_count(self.step);
        let sel = self.selected[self.step.index()];
        if sel >= start {
            match self.step {
                Step::Identify => self.activate_order_row(sel - start),
                Step::Verify => self.activate_candidate_row(sel - start),
                Step::Simulate => self.activate_sweep_row(sel - start),
                _ => {}
            }
            return;
        }
        let Some(def) = self.selected_def() else {
            return;
        };
        let r = match def.editor {
            Editor::Number(_) => {
                self.edit(def);
                Ok(())
            }
            Editor::Choice(Choice {
                on_enter: Some(run),
                ..
            }) => run(self),
            Editor::Choice(_) | Editor::Toggle(_) => {
                self.adjust(def.id, 1, false);
                Ok(())
            }
            Editor::Button(run) => run(self),
        };
        if let Err(e) = r {
            self.say(Level::Error, e.to_string());
        }
    }
}
