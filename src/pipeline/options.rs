//! The options of the per-image analysis: parsed values, checked once, hashed into every result.

use semvis_fractal::SeriesKind;
use semvis_image::CropSpec;
use semvis_measures::phase::{Background, Denoise, MinArea, Preprocess, Split};
use semvis_visibility::nodes::NodeSpec;
use semvis_visibility::Criterion;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Every option of the per-image analysis, with defaults; written into each result JSON and hashed
/// into [`parameter_hash`] so a result is reused only for the same options.
///
/// The typed values serialise to the strings a user writes (`"random:1000"`, `"auto"`, `"noise"`,
/// `"horizontal": false`), so result files name their options in the command line's words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AnalyzeOptions {
    /// Node set of the 3D visibility network. Default `random:1000`.
    #[serde(with = "as_text")]
    pub nodes: NodeSpec,
    /// Longer side, pixels, of the block-mean resampled field the network is built on; `None`
    /// builds it on the full-resolution field. Default 256.
    pub resample: Option<usize>,
    /// Databar removal. Default `auto`.
    #[serde(with = "as_text")]
    pub crop: CropSpec,
    /// Visibility criterion of the network (stored as `"horizontal": true/false`). Default natural.
    #[serde(rename = "horizontal", with = "criterion_flag")]
    pub criterion: Criterion,
    /// Subtract the least-squares plane from the heights before every stage. Default false.
    pub level: bool,
    /// Base seed; each image's seed is derived from it and the image's name. Default 1.
    pub seed: u64,
    /// Page of a multi-page TIFF, counted from 1. Default 1.
    pub page: usize,
    /// Pixel size override, metres; `None` uses the metadata. Default `None`.
    pub pixel_size_m: Option<f64>,
    /// Refuse images declaring more pixels than this. Default 2^27.
    pub max_pixels: u64,
    /// How the Hurst estimators read the heights: as a noise (the article) or as a path.
    /// Default noise.
    #[serde(with = "as_text")]
    pub hurst_as: SeriesKind,
    /// Grey level above which a pixel is foreground for box counting; `None`: Otsu. Default `None`.
    pub threshold: Option<f64>,
    /// Dark pixels are the box-counting foreground instead. Default false.
    pub invert: bool,
    /// Write the PNG figures. Default false.
    pub figures: bool,
    /// Lattice side (nodes per row and column) of the network drawn in the network figure.
    /// Default 12.
    pub figure_lattice: u32,
    /// Write the network's edge list `<name>.edges`. Default false.
    pub edges: bool,
    /// Largest R/S window and DFA segment of the Hurst fits of the joined rows. Default: a
    /// quarter of the joined rows, at most 2^15 samples (not written into the JSON then, so
    /// results of earlier versions keep their hash).
    #[serde(
        default,
        with = "as_text",
        skip_serializing_if = "MaxWindow::is_quarter_series"
    )]
    pub hurst_max_window: MaxWindow,
    /// Flat-field correction before the phase's threshold (`none`, `poly:K`). Default none (not
    /// written into the JSON then, so earlier results keep their hash).
    #[serde(default, with = "as_text", skip_serializing_if = "is_default")]
    pub background: Background,
    /// Denoising before the phase's threshold (`none`, `gaussian:SIGMA`). Default none.
    #[serde(default, with = "as_text", skip_serializing_if = "is_default")]
    pub denoise: Denoise,
    /// Fill holes in the phase's particles. Default false.
    #[serde(default, skip_serializing_if = "is_default")]
    pub fill_holes: bool,
    /// Remove phase particles smaller than this: pixels (a JSON number, 0: keep all) or square
    /// micrometres (`"0.05um2"`). Default 0.
    #[serde(default, with = "min_area_json", skip_serializing_if = "is_default")]
    pub min_area: MinArea,
    /// Separate touching phase particles (`none`, `watershed`). Default none.
    #[serde(default, with = "as_text", skip_serializing_if = "is_default")]
    pub split: Split,
    /// The stages to run (`read,phase,network,measures,fractal,texture,figures`); the others' columns
    /// stay empty. Default all (not written into the JSON then, so earlier results keep their
    /// hash).
    #[serde(default, with = "as_text", skip_serializing_if = "is_default")]
    pub stages: StageSet,
    /// The form removed before the surface texture (`none`, `plane`, `poly:K`). Default plane
    /// (not written into the JSON then).
    #[serde(default, skip_serializing_if = "is_default")]
    pub texture_level: semvis_fractal::Levelling,
}

/// A set of the per-image stages of `analyze --stages`: read (always), phase (area fraction,
/// point count, particles), network (the visibility network and its graph measures), measures
/// (the extreme number, with the network), fractal (Hurst exponents, box counting), texture
/// (ISO 25178-2 surface texture and the PSD) and figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StageSet(u8);

impl StageSet {
    /// The stages' names, in pipeline order; bit `i` of the set is `NAMES[i]`.
    pub const NAMES: [&'static str; 7] = [
        "read", "phase", "network", "measures", "fractal", "texture", "figures",
    ];

    /// Every stage.
    pub const ALL: StageSet = StageSet(0b111_1111);

    /// Whether the set holds the stage `name` (one of [`StageSet::NAMES`]).
    pub fn has(self, name: &str) -> bool {
        let i = Self::NAMES
            .iter()
            .position(|n| *n == name)
            .unwrap_or_else(|| panic!("unknown stage {name}"));
        self.0 & (1 << i) != 0
    }

    /// Whether every stage of `self` is in `other`.
    pub fn is_subset(self, other: StageSet) -> bool {
        self.0 & !other.0 == 0
    }

    /// The stages of `self` that need one of `self` missing, with it: measures needs the
    /// network; figures need the network, the fractal stage and the phase.
    pub fn missing_needs(self) -> Vec<(&'static str, &'static str)> {
        let mut missing = Vec::new();
        let needs: [(&str, &[&str]); 2] = [
            ("measures", &["network"]),
            ("figures", &["network", "fractal", "phase"]),
        ];
        for (stage, wants) in needs {
            if self.has(stage) {
                missing.extend(wants.iter().filter(|w| !self.has(w)).map(|w| (stage, *w)));
            }
        }
        missing
    }
}

impl StageSet {
    /// Read and the stages that ran (figures counted as run: they add files, not columns).
    pub fn of(phase: bool, network: bool, measures: bool, fractal: bool, texture: bool) -> Self {
        let bit = |on: bool, i: u8| if on { 1u8 << i } else { 0 };
        StageSet(
            1 | bit(phase, 1)
                | bit(network, 2)
                | bit(measures, 3)
                | bit(fractal, 4)
                | bit(texture, 5)
                | 1 << 6,
        )
    }

    /// Whether this is every stage.
    pub fn is_all(&self) -> bool {
        *self == StageSet::ALL
    }
}

impl serde::Serialize for StageSet {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for StageSet {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl Default for StageSet {
    fn default() -> Self {
        StageSet::ALL
    }
}

impl std::fmt::Display for StageSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if *self == StageSet::ALL {
            return f.write_str("all");
        }
        let names: Vec<&str> = Self::NAMES
            .iter()
            .filter(|n| self.has(n))
            .copied()
            .collect();
        f.write_str(&names.join(","))
    }
}

impl std::str::FromStr for StageSet {
    type Err = String;

    /// Parses `all` or a comma-separated list of [`StageSet::NAMES`] (any order; read is always
    /// included).
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim() == "all" {
            return Ok(StageSet::ALL);
        }
        let mut bits = 1u8; // read
        for name in s.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            match Self::NAMES.iter().position(|n| *n == name) {
                Some(i) => bits |= 1 << i,
                None => {
                    return Err(format!(
                        "{name:?}: unknown stage (the stages are {})",
                        Self::NAMES.join(", ")
                    ))
                }
            }
        }
        Ok(StageSet(bits))
    }
}

/// Whether `v` is its type's default (an option left out of the JSON).
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// The largest window of the Hurst fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MaxWindow {
    /// A quarter of the joined rows (at most 2^15 samples): `quarter-series`.
    #[default]
    QuarterSeries,
    /// Half a row of the field (`half-row`): every window lies within at most two rows, and most
    /// within one, so the fit sees the surface rather than the seams between joined rows.
    HalfRow,
    /// This many samples.
    Samples(usize),
}

impl MaxWindow {
    fn is_quarter_series(&self) -> bool {
        *self == MaxWindow::QuarterSeries
    }

    /// The window in samples for a field of `cols` columns (`None`: the estimators' default).
    pub fn samples(self, cols: usize) -> Option<usize> {
        match self {
            MaxWindow::QuarterSeries => None,
            MaxWindow::HalfRow => Some(cols / 2),
            MaxWindow::Samples(n) => Some(n),
        }
    }
}

impl std::fmt::Display for MaxWindow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaxWindow::QuarterSeries => f.write_str("quarter-series"),
            MaxWindow::HalfRow => f.write_str("half-row"),
            MaxWindow::Samples(n) => write!(f, "{n}"),
        }
    }
}

impl std::str::FromStr for MaxWindow {
    type Err = String;

    /// Parses `quarter-series`, `half-row` or a number of samples (at least 16).
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "quarter-series" => Ok(MaxWindow::QuarterSeries),
            "half-row" => Ok(MaxWindow::HalfRow),
            t => match t.parse::<usize>() {
                Ok(n) if n >= 16 => Ok(MaxWindow::Samples(n)),
                _ => Err(format!(
                    "{s:?}: expected quarter-series, half-row or a window of at least 16 samples"
                )),
            },
        }
    }
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            nodes: NodeSpec::Random { count: 1000 },
            resample: Some(256),
            crop: CropSpec::Auto,
            criterion: Criterion::Natural,
            level: false,
            seed: 1,
            page: 1,
            pixel_size_m: None,
            max_pixels: semvis_image::DEFAULT_MAX_PIXELS,
            hurst_as: SeriesKind::Noise,
            threshold: None,
            invert: false,
            figures: false,
            figure_lattice: 12,
            edges: false,
            hurst_max_window: MaxWindow::QuarterSeries,
            background: Background::None,
            denoise: Denoise::None,
            fill_holes: false,
            min_area: MinArea::Px(0),
            split: Split::None,
            stages: StageSet::ALL,
            texture_level: semvis_fractal::Levelling::Plane,
        }
    }
}

/// The named option sets of `semvis analyze --preset`.
pub const PRESETS: [&str; 3] = ["default", "article", "carbide"];

impl AnalyzeOptions {
    /// The article's features, x3, x4 and x5, as its text and tables best support them (the
    /// reasons are in README.md, "The article preset"): x5 the density of the all-node 3D
    /// visibility network of the micrograph block-averaged to a 16-pixel longer side; x4 = 3 - H
    /// with H the calibrated R/S exponent of the rows laid end to end (the article's one long
    /// series, fitted over all its windows); x3 the box-counting dimension of the Otsu-binarised
    /// micrograph.
    pub fn article() -> Self {
        AnalyzeOptions {
            nodes: NodeSpec::All,
            resample: Some(16),
            ..AnalyzeOptions::default()
        }
    }

    /// The carbide recipe: the defaults, and the phase measured after a degree-2 polynomial
    /// background is fitted to the matrix and removed (illumination gradients, vignetting; keeps
    /// particles of any size), the least Gaussian smoothing after which the measurement is not
    /// fragile (`gaussian:auto`: shot noise, without merging close particles more than the noise
    /// requires), holes filled, particles below 3 pixels dropped (specks of noise) and touching
    /// particles split by the distance-transform watershed. For well-lit, low-noise micrographs
    /// it changes the area fraction little; not for phases whose particles are 1-2 pixels across
    /// (they are smoothed or dropped), nor for backgrounds that vary faster than a quadratic (try
    /// `--background rolling-ball:auto`), nor when elongated particles must not be cut (`--split
    /// none`).
    pub fn carbide() -> Self {
        AnalyzeOptions {
            background: Background::Poly(2),
            denoise: Denoise::GaussianAuto,
            fill_holes: true,
            min_area: MinArea::Px(3),
            split: Split::Watershed,
            ..AnalyzeOptions::default()
        }
    }

    /// The options of a preset by name (see [`PRESETS`]).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "default" => Some(AnalyzeOptions::default()),
            "article" => Some(AnalyzeOptions::article()),
            "carbide" => Some(AnalyzeOptions::carbide()),
            _ => None,
        }
    }

    /// The phase's filters (see [`semvis_measures::phase::Preprocess`]).
    pub fn preprocess(&self) -> Preprocess {
        Preprocess {
            background: self.background,
            denoise: self.denoise,
            fill_holes: self.fill_holes,
            min_area: self.min_area,
            split: self.split,
        }
    }

    /// The measurement protocol these options follow: the name of the preset whose measurement
    /// options they equal (`article`, `default`), else `custom-` and the first 12 hex digits of
    /// the hash of the measurement options. Options that only add output files (figures, edge
    /// lists) do not change the protocol.
    pub fn protocol(&self) -> String {
        let measured = self.measurement();
        for name in PRESETS {
            if AnalyzeOptions::preset(name).map(|p| p.measurement()) == Some(measured.clone()) {
                return name.to_string();
            }
        }
        format!("custom-{}", &parameter_hash(&measured)[..12])
    }

    /// The protocol of the features other than the phase's (network, measures, fractal; the
    /// article's x3, x4, x5): [`AnalyzeOptions::protocol`] of these options with the phase's
    /// filters at their defaults, which change none of those features. `--preset article` with
    /// the carbide recipe's filters is `custom-...` but of image protocol `article`.
    pub fn image_protocol(&self) -> String {
        let d = AnalyzeOptions::default();
        AnalyzeOptions {
            background: d.background,
            denoise: d.denoise,
            fill_holes: d.fill_holes,
            min_area: d.min_area,
            split: d.split,
            ..self.clone()
        }
        .protocol()
    }

    /// These options without the ones that only add output files.
    fn measurement(&self) -> AnalyzeOptions {
        let d = AnalyzeOptions::default();
        AnalyzeOptions {
            figures: d.figures,
            figure_lattice: d.figure_lattice,
            edges: d.edges,
            ..self.clone()
        }
    }
}

/// The options' names, as in the result JSON and [`AnalyzeOptions::layered`] (the command
/// line's flags with `_` for `-`; `pixel_size_m` is `--pixel-size`, `hurst_as` is `--as`).
pub const OPTION_NAMES: [&str; 23] = [
    "nodes",
    "resample",
    "crop",
    "horizontal",
    "level",
    "seed",
    "page",
    "pixel_size_m",
    "max_pixels",
    "hurst_as",
    "threshold",
    "invert",
    "figures",
    "figure_lattice",
    "edges",
    "hurst_max_window",
    "background",
    "denoise",
    "fill_holes",
    "min_area",
    "split",
    "stages",
    "texture_level",
];

impl AnalyzeOptions {
    /// Every option by its name in [`OPTION_NAMES`], with the values the result JSON leaves out
    /// at their defaults (the largest Hurst window, the phase's filters) filled in.
    pub fn to_json_map(&self) -> serde_json::Map<String, serde_json::Value> {
        use serde_json::Value;
        let Value::Object(mut m) = serde_json::to_value(self).expect("options serialise") else {
            unreachable!("options serialise to an object")
        };
        let fill: [(&str, Value); 8] = [
            ("hurst_max_window", self.hurst_max_window.to_string().into()),
            ("background", self.background.to_string().into()),
            ("denoise", self.denoise.to_string().into()),
            ("fill_holes", self.fill_holes.into()),
            ("min_area", min_area_json::value(&self.min_area)),
            ("split", self.split.to_string().into()),
            ("stages", self.stages.to_string().into()),
            ("texture_level", self.texture_level.to_string().into()),
        ];
        for (k, v) in fill {
            m.entry(k).or_insert(v);
        }
        m
    }

    /// The one precedence rule of options, shared by the command line and the Python package:
    /// the options the user gave (`given`, by [`OPTION_NAMES`], values as in the result JSON,
    /// `resample` 0 for full resolution) beat the preset's, whatever their value (an option
    /// typed equal to the built-in default still beats the preset), and the preset beats the
    /// defaults. An unknown name or a value of the wrong form is an error naming the option.
    pub fn layered(
        preset: &str,
        given: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<Self, OptionError> {
        Self::layered_over(preset, &[given])
    }

    /// [`AnalyzeOptions::layered`] with several layers of given options, each beating the ones
    /// before it and the preset: a protocol file's options, then the command line's.
    pub fn layered_over(
        preset: &str,
        layers: &[&serde_json::Map<String, serde_json::Value>],
    ) -> Result<Self, OptionError> {
        use serde_json::Value;
        let base = AnalyzeOptions::preset(preset).ok_or_else(|| OptionError {
            option: "preset",
            value: preset.to_string(),
            reason: format!("expected one of {}", PRESETS.join(", ")),
        })?;
        let Value::Object(mut json) = serde_json::to_value(&base).expect("options serialise")
        else {
            unreachable!("options serialise to an object")
        };
        for (key, value) in layers.iter().flat_map(|given| given.iter()) {
            let Some(&option) = OPTION_NAMES.iter().find(|n| *n == key) else {
                return Err(OptionError {
                    option: "option",
                    value: key.clone(),
                    reason: format!(
                        "unknown option; the options are {}",
                        OPTION_NAMES.join(", ")
                    ),
                });
            };
            let value = match (option, value) {
                ("resample", v) if v.as_u64() == Some(0) => Value::Null,
                (_, v) => v.clone(),
            };
            json.insert(key.clone(), value.clone());
            // Checked one at a time, so that an error names its option.
            if let Err(e) = serde_json::from_value::<AnalyzeOptions>(Value::Object(json.clone())) {
                return Err(OptionError {
                    option,
                    value: value.to_string(),
                    reason: e.to_string(),
                });
            }
        }
        Ok(serde_json::from_value(Value::Object(json)).expect("checked above"))
    }
}

/// An option value outside its range. `option` is the field of [`AnalyzeOptions`]; the command
/// line adds its own flag name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{option} {value}: {reason}")]
pub struct OptionError {
    /// The field, e.g. `page`.
    pub option: &'static str,
    /// The value given, as text.
    pub value: String,
    /// What is wrong with it.
    pub reason: String,
}

impl AnalyzeOptions {
    /// Checks the ranges of the values (their syntax was checked when they were parsed). A batch
    /// checks once before any image is read.
    pub fn validate(&self) -> Result<(), OptionError> {
        let bad = |option, value: String, reason: String| {
            Err(OptionError {
                option,
                value,
                reason,
            })
        };
        if self.page == 0 {
            return bad("page", "0".into(), "pages count from 1".into());
        }
        if let Some(r) = self.resample {
            if r < semvis_image::MIN_SIDE {
                return bad(
                    "resample",
                    r.to_string(),
                    format!("below {} pixels", semvis_image::MIN_SIDE),
                );
            }
        }
        if let Some(p) = self.pixel_size_m {
            if !(p.is_finite() && p > 0.0) {
                return bad(
                    "pixel_size_m",
                    p.to_string(),
                    "not a positive length in metres".into(),
                );
            }
        }
        if let Some(t) = self.threshold {
            if !t.is_finite() {
                return bad("threshold", t.to_string(), "not a finite grey level".into());
            }
        }
        if let Some((stage, need)) = self.stages.missing_needs().first() {
            return bad(
                "stages",
                self.stages.to_string(),
                format!("{stage} needs the {need} stage"),
            );
        }
        if self.figure_lattice < 2 {
            return bad(
                "figure_lattice",
                self.figure_lattice.to_string(),
                "needs at least 2 nodes per side".into(),
            );
        }
        Ok(())
    }
}

/// Hex SHA-256 of the options' JSON: equal options, equal hash.
pub fn parameter_hash(options: &AnalyzeOptions) -> String {
    let json = serde_json::to_vec(options).expect("options serialise");
    hex(&Sha256::digest(&json))
}

/// Lower-case hex of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The seed of one image: the first 8 bytes (little-endian) of SHA-256 over a fixed tag, the base
/// seed (8 bytes, little-endian) and the image's name (UTF-8).
pub fn image_seed(base: u64, name: &str) -> u64 {
    let mut h = Sha256::new();
    h.update(b"semvis image seed\0");
    h.update(base.to_le_bytes());
    h.update(name.as_bytes());
    let d = h.finalize();
    u64::from_le_bytes(d[..8].try_into().expect("8 bytes"))
}

/// Serde through `Display` and `FromStr`: a value is stored as the text a user writes.
mod as_text {
    use serde::{de::Error, Deserialize, Deserializer, Serializer};
    use std::fmt::Display;
    use std::str::FromStr;

    pub fn serialize<T: Display, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(v)
    }

    pub fn deserialize<'de, T, D>(d: D) -> Result<T, D::Error>
    where
        T: FromStr,
        T::Err: Display,
        D: Deserializer<'de>,
    {
        let text = String::deserialize(d)?;
        text.parse().map_err(D::Error::custom)
    }
}

/// The JSON value of a minimum area as the result JSON holds it (pixels a number, square
/// micrometres text), for option layering.
pub fn min_area_value(a: &MinArea) -> serde_json::Value {
    min_area_json::value(a)
}

/// Serde of the minimum area: pixels as a number (as before areas in micrometres, so earlier
/// results keep their hash), square micrometres as text (`"0.05um2"`); text of pixels is read too.
pub(crate) mod min_area_json {
    use semvis_measures::phase::MinArea;
    use serde::{de::Error, Deserialize, Deserializer, Serialize, Serializer};

    /// The JSON value of `a`.
    pub fn value(a: &MinArea) -> serde_json::Value {
        match a {
            MinArea::Px(n) => (*n).into(),
            MinArea::Um2(_) => a.to_string().into(),
        }
    }

    pub fn serialize<S: Serializer>(a: &MinArea, s: S) -> Result<S::Ok, S::Error> {
        value(a).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<MinArea, D::Error> {
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::Number(n) => n
                .as_u64()
                .map(|n| MinArea::Px(n as usize))
                .ok_or_else(|| D::Error::custom(format!("{n}: expected whole pixels"))),
            serde_json::Value::String(s) => s.parse().map_err(D::Error::custom),
            other => Err(D::Error::custom(format!(
                "{other}: expected whole pixels or an area such as \"0.05um2\""
            ))),
        }
    }
}

/// Serde of the criterion as the flag `horizontal` (true: horizontal, false: natural).
mod criterion_flag {
    use semvis_visibility::Criterion;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(c: &Criterion, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bool(*c == Criterion::Horizontal)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Criterion, D::Error> {
        Ok(if bool::deserialize(d)? {
            Criterion::Horizontal
        } else {
            Criterion::Natural
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn given(pairs: &[(&str, serde_json::Value)]) -> serde_json::Map<String, serde_json::Value> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    }

    #[test]
    fn layered_options_beat_the_preset_even_at_the_default_value() {
        use serde_json::json;
        let article = AnalyzeOptions::article();
        // Nothing given: the preset.
        assert_eq!(
            AnalyzeOptions::layered("article", &given(&[])).unwrap(),
            article
        );
        // The defaults typed: they win over the preset's values.
        let o = AnalyzeOptions::layered(
            "article",
            &given(&[("resample", json!(256)), ("nodes", json!("random:1000"))]),
        )
        .unwrap();
        assert_eq!(o.resample, Some(256));
        assert_eq!(o.nodes, NodeSpec::Random { count: 1000 });
        assert_eq!(o, AnalyzeOptions::default());
        // Resample 0 is full resolution; the untouched fields keep the preset's.
        let o = AnalyzeOptions::layered("article", &given(&[("resample", json!(0))])).unwrap();
        assert_eq!((o.resample, o.nodes), (None, NodeSpec::All));
        // Every option name is accepted with its default's JSON value.
        let d = AnalyzeOptions::default().to_json_map();
        assert_eq!(d.len(), OPTION_NAMES.len());
        for name in OPTION_NAMES {
            let v = d[name].clone();
            let o = AnalyzeOptions::layered("default", &given(&[(name, v)])).unwrap();
            assert_eq!(o, AnalyzeOptions::default(), "{name}");
        }
    }

    #[test]
    fn layered_options_name_what_is_wrong() {
        use serde_json::json;
        let e =
            AnalyzeOptions::layered("default", &given(&[("colour", json!("red"))])).unwrap_err();
        assert_eq!((e.option, e.value.as_str()), ("option", "colour"));
        let e =
            AnalyzeOptions::layered("default", &given(&[("nodes", json!("some"))])).unwrap_err();
        assert_eq!(e.option, "nodes");
        let e = AnalyzeOptions::layered("nope", &given(&[])).unwrap_err();
        assert_eq!((e.option, e.value.as_str()), ("preset", "nope"));
    }

    /// The hash of the default options as the string-typed options of semvis 0.1.0 made it: result
    /// folders written then stay resumable.
    const DEFAULT_HASH: &str = "282cdde606019eeb559d447ce517701001d910f4859df30766c06293b19737c2";

    #[test]
    fn default_options_keep_their_json_and_hash() {
        let o = AnalyzeOptions::default();
        assert_eq!(
            serde_json::to_string(&o).unwrap(),
            r#"{"nodes":"random:1000","resample":256,"crop":"auto","horizontal":false,"level":false,"seed":1,"page":1,"pixel_size_m":null,"max_pixels":134217728,"hurst_as":"noise","threshold":null,"invert":false,"figures":false,"figure_lattice":12,"edges":false}"#
        );
        assert_eq!(parameter_hash(&o), DEFAULT_HASH);
    }

    #[test]
    fn typed_values_round_trip_through_their_text() {
        let o = AnalyzeOptions {
            nodes: NodeSpec::Lattice { rows: 3, cols: 7 },
            crop: CropSpec::Rect {
                x: 1,
                y: 2,
                w: 30,
                h: 40,
            },
            criterion: Criterion::Horizontal,
            hurst_as: SeriesKind::Path,
            ..Default::default()
        };
        let json = serde_json::to_value(&o).unwrap();
        assert_eq!(json["nodes"], "lattice:3x7");
        assert_eq!(json["crop"], "1,2,30,40");
        assert_eq!(json["horizontal"], true);
        assert_eq!(json["hurst_as"], "path");
        let back: AnalyzeOptions = serde_json::from_value(json).unwrap();
        assert_eq!(back, o);
        for crop in ["bottom:12", "none", "auto"] {
            let c: CropSpec = crop.parse().unwrap();
            assert_eq!(c.to_string(), crop);
        }
        for nodes in ["all", "extrema", "random:5", "lattice:2x9"] {
            let n: NodeSpec = nodes.parse().unwrap();
            assert_eq!(n.to_string(), nodes);
        }
        // A bad stored value is a deserialisation error, not a silent default.
        assert!(serde_json::from_str::<AnalyzeOptions>(r#"{"nodes":"grid"}"#).is_err());
    }

    #[test]
    fn seeds_depend_on_name_and_base_only() {
        assert_eq!(image_seed(1, "a.tif"), image_seed(1, "a.tif"));
        assert_ne!(image_seed(1, "a.tif"), image_seed(2, "a.tif"));
        assert_ne!(image_seed(1, "a.tif"), image_seed(1, "sub/a.tif"));
    }

    #[test]
    fn parameter_hash_tracks_every_option() {
        let a = AnalyzeOptions::default();
        let mut b = a.clone();
        assert_eq!(parameter_hash(&a), parameter_hash(&b));
        b.nodes = NodeSpec::Random { count: 999 };
        assert_ne!(parameter_hash(&a), parameter_hash(&b));
        let mut c = a.clone();
        c.figures = true;
        assert_ne!(parameter_hash(&a), parameter_hash(&c));
        // Defaults round-trip through JSON, missing keys taking their defaults.
        let back: AnalyzeOptions = serde_json::from_str("{}").unwrap();
        assert_eq!(back, a);
    }

    #[test]
    fn out_of_range_values_are_named_without_flags() {
        let e = AnalyzeOptions {
            page: 0,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!((e.option, e.value.as_str()), ("page", "0"));
        assert!(!e.to_string().contains("--"), "{e}");
        let e = AnalyzeOptions {
            resample: Some(1),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.option, "resample");
        let e = AnalyzeOptions {
            figure_lattice: 1,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.option, "figure_lattice");
        assert!(AnalyzeOptions::default().validate().is_ok());
    }

    #[test]
    fn protocols_name_the_preset_whose_measurements_the_options_equal() {
        assert_eq!(AnalyzeOptions::default().protocol(), "default");
        assert_eq!(AnalyzeOptions::article().protocol(), "article");
        // Output files do not change what was measured.
        let with_figures = AnalyzeOptions {
            figures: true,
            edges: true,
            figure_lattice: 5,
            ..AnalyzeOptions::article()
        };
        assert_eq!(with_figures.protocol(), "article");
        let other = AnalyzeOptions {
            resample: Some(24),
            ..AnalyzeOptions::article()
        };
        let p = other.protocol();
        assert!(
            p.starts_with("custom-") && p.len() == "custom-".len() + 12,
            "{p}"
        );
        assert_ne!(
            p,
            AnalyzeOptions {
                seed: 2,
                ..other.clone()
            }
            .protocol()
        );
        // The article preset: every node of the field averaged to 16 pixels.
        let a = AnalyzeOptions::article();
        assert_eq!((a.nodes, a.resample), (NodeSpec::All, Some(16)));
        assert_eq!(AnalyzeOptions::preset("article"), Some(a));
        assert_eq!(AnalyzeOptions::preset("nonsense"), None);
    }

    #[test]
    fn max_windows_parse_and_resolve_per_field() {
        for text in ["quarter-series", "half-row", "64"] {
            assert_eq!(text.parse::<MaxWindow>().unwrap().to_string(), text);
        }
        assert!("8".parse::<MaxWindow>().is_err());
        assert_eq!(MaxWindow::HalfRow.samples(1024), Some(512));
        assert_eq!(MaxWindow::QuarterSeries.samples(1024), None);
        // A non-default window is written into the JSON, and so into the hash.
        let o = AnalyzeOptions {
            hurst_max_window: MaxWindow::HalfRow,
            ..Default::default()
        };
        assert_eq!(
            serde_json::to_value(&o).unwrap()["hurst_max_window"],
            "half-row"
        );
        assert_ne!(parameter_hash(&o), DEFAULT_HASH);
    }
}

/// The formats of a protocol file (`analyze --options FILE`, `--print-options`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptionsFormat {
    /// A TOML table: `preset = "carbide"`, `nodes = "random:1000"`, `resample = 0` (full
    /// resolution), ...
    Toml,
    /// A JSON object with the same keys and values (`"resample": null` for full resolution).
    Json,
}

impl std::str::FromStr for OptionsFormat {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "toml" => Ok(OptionsFormat::Toml),
            "json" => Ok(OptionsFormat::Json),
            other => Err(format!("{other:?}: expected toml or json")),
        }
    }
}

impl OptionsFormat {
    /// The format a file name says (`.json`: JSON, else TOML), the file's extension.
    pub fn of_path(path: &std::path::Path) -> (Self, &'static str) {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("json") => (OptionsFormat::Json, "json"),
            _ => (OptionsFormat::Toml, "toml"),
        }
    }
}

/// A lab's protocol as a file: a preset to start from (optional) and options by their names in
/// [`OPTION_NAMES`], values as in the result JSON (`"random:1000"`, `"poly:2"`, `true`, ...).
/// Loaded by `semvis analyze --options FILE`, written by `--print-options`; the command line's
/// options beat the file's, the file's beat its preset's, the preset's beat the defaults
/// ([`AnalyzeOptions::layered_over`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProtocolFile {
    /// The preset named by the file (`preset = "carbide"`), if any.
    pub preset: Option<String>,
    /// The options the file sets.
    pub options: serde_json::Map<String, serde_json::Value>,
    /// How the file's lab groups images into specimens (`specimen_from = "folder"`, as
    /// `--specimen-from`), if it says: a batch option (it changes no image's result), so not part
    /// of the parameter hash.
    pub specimen_from: Option<String>,
}

/// A protocol file that cannot be used: `file` and what is wrong (the parser's message with its
/// line, an unknown option, a value of the wrong form).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct ProtocolError {
    /// The file, as given.
    pub file: String,
    /// What is wrong with it.
    pub problem: String,
}

impl ProtocolFile {
    /// Parses a protocol's text. `file` names it in errors. Every key must be `preset` or an
    /// option of [`OPTION_NAMES`], and every value of the option's form.
    pub fn parse(text: &str, format: OptionsFormat, file: &str) -> Result<Self, ProtocolError> {
        use serde_json::Value;
        let problem = |p: String| ProtocolError {
            file: file.to_string(),
            problem: p,
        };
        let value: Value = match format {
            OptionsFormat::Json => serde_json::from_str(text)
                .map_err(|e| problem(format!("not a JSON protocol: {e}")))?,
            OptionsFormat::Toml => toml::from_str::<Value>(text)
                .map_err(|e| problem(format!("not a TOML protocol: {}", e.to_string().trim())))?,
        };
        let Value::Object(mut options) = value else {
            return Err(problem(
                "expected a table (TOML) or an object (JSON) of options".into(),
            ));
        };
        let preset = match options.remove("preset") {
            None => None,
            Some(Value::String(p)) if AnalyzeOptions::preset(&p).is_some() => Some(p),
            Some(other) => {
                return Err(problem(format!(
                    "preset {other}: expected one of {}",
                    PRESETS.join(", ")
                )))
            }
        };
        let specimen_from = match options.remove("specimen_from") {
            None => None,
            Some(Value::String(rule)) => {
                rule.parse::<super::grouping::SpecimenRule>()
                    .map_err(|e| problem(format!("specimen_from {e}")))?;
                Some(rule)
            }
            Some(other) => {
                return Err(problem(format!(
                    "specimen_from {other}: expected a rule such as \"folder\""
                )))
            }
        };
        let protocol = ProtocolFile {
            preset,
            options,
            specimen_from,
        };
        // Checked now, so that an error names the file rather than surfacing mid-batch.
        protocol
            .layered(None, &serde_json::Map::new())
            .map_err(|e| problem(e.to_string()))?;
        Ok(protocol)
    }

    /// Reads a protocol file; the format by its extension (`.json`, else TOML).
    pub fn read(path: &std::path::Path) -> Result<Self, ProtocolError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ProtocolError {
            file: file.clone(),
            problem: e.to_string(),
        })?;
        ProtocolFile::parse(&text, OptionsFormat::of_path(path).0, &file)
    }

    /// The options of this protocol under the command line's: `preset` (the command line's
    /// `--preset` when typed) else the file's preset else `default`; then the file's options;
    /// then `given` (the options typed on the command line).
    pub fn layered(
        &self,
        preset: Option<&str>,
        given: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<AnalyzeOptions, OptionError> {
        let preset = preset.or(self.preset.as_deref()).unwrap_or("default");
        AnalyzeOptions::layered_over(preset, &[&self.options, given])
    }
}

impl AnalyzeOptions {
    /// These options as a protocol file in `format`, every option spelled out (so the file
    /// does not depend on the presets' definitions), with `preset` recorded for the reader and
    /// the batch's `specimen_from` rule:
    /// [`ProtocolFile::parse`] of the text gives these options back. TOML has no null: an
    /// unset pixel size or threshold is left out (the preset's, i.e. unset) and full
    /// resolution is `resample = 0`. An error when TOML cannot hold a value (integers above
    /// 2^63 - 1).
    pub fn to_protocol(
        &self,
        preset: &str,
        specimen_from: &str,
        format: OptionsFormat,
    ) -> Result<String, String> {
        use serde_json::Value;
        let map = self.to_json_map();
        // In the order of OPTION_NAMES, the preset first, the grouping last.
        let mut entries: Vec<(&str, Value)> = vec![("preset", preset.into())];
        entries.extend(OPTION_NAMES.iter().map(|&k| (k, map[k].clone())));
        entries.push(("specimen_from", specimen_from.into()));
        match format {
            OptionsFormat::Json => {
                let lines: Vec<String> = entries
                    .iter()
                    .map(|(k, v)| format!("  {}: {v}", Value::from(*k)))
                    .collect();
                Ok(format!("{{\n{}\n}}\n", lines.join(",\n")))
            }
            OptionsFormat::Toml => {
                let mut text = format!(
                    "# semvis analyze protocol ({}): `semvis analyze --options FILE`.\n\
                     # Options typed on the command line beat these.\n",
                    self.protocol()
                );
                for (k, v) in entries {
                    let v = match (k, v) {
                        ("resample", Value::Null) => Value::from(0),
                        (_, Value::Null) => continue,
                        (_, v) => v,
                    };
                    let mut one = serde_json::Map::new();
                    one.insert(k.to_string(), v);
                    text.push_str(
                        &toml::to_string(&Value::Object(one))
                            .map_err(|e| format!("{k} does not fit TOML: {e}"))?,
                    );
                }
                Ok(text)
            }
        }
    }
}

#[cfg(test)]
mod stage_set_tests {
    use super::StageSet;

    #[test]
    fn stage_lists_parse_in_any_order_and_print_in_pipeline_order() {
        let s: StageSet = "fractal, phase".parse().unwrap();
        assert_eq!(s.to_string(), "read,phase,fractal");
        assert!(s.has("read") && s.has("phase") && s.has("fractal"));
        assert!(!s.has("network") && !s.has("figures"));
        assert_eq!("all".parse::<StageSet>().unwrap(), StageSet::ALL);
        let every = "read,phase,network,measures,fractal,texture,figures";
        assert_eq!(every.parse::<StageSet>().unwrap(), StageSet::ALL);
        // The six stages of the releases before the texture stage are not all any more.
        let six: StageSet = "read,phase,network,measures,fractal,figures"
            .parse()
            .unwrap();
        assert_eq!(
            six.to_string(),
            "read,phase,network,measures,fractal,figures"
        );
        assert!(!six.has("texture"));
        assert_eq!(StageSet::ALL.to_string(), "all");
        assert!(s.is_subset(StageSet::ALL) && !StageSet::ALL.is_subset(s));
        assert!("read,mesh".parse::<StageSet>().is_err());
    }

    #[test]
    fn a_stage_needs_what_it_draws_on() {
        let needs = |t: &str| t.parse::<StageSet>().unwrap().missing_needs();
        assert_eq!(needs("measures"), [("measures", "network")]);
        assert_eq!(
            needs("figures,phase"),
            [("figures", "network"), ("figures", "fractal")]
        );
        assert!(needs("network,measures").is_empty());
        assert!(StageSet::ALL.missing_needs().is_empty());
    }
}
