//! The FMU's variables and its `modelDescription.xml` (FMI 2.0, co-simulation), both made
//! from the scenario the FMU carries in `resources/scenario.toml`: the exporter writes the
//! XML from it and the binary rebuilds the same variable table from it at instantiation, so
//! the value references agree by construction (the GUID, a hash of that text, checks it).

use motodyn::cosim::{Interface, ParamValue, INPUTS};
use motodyn::error::ParamErrors;
use motodyn::scenario::Scenario;

/// The FMU's model identifier: the name of its binary (`binaries/linux64/motodyn.so`) and
/// the prefix of nothing (the functions are exported with their standard names).
pub const MODEL_IDENTIFIER: &str = "motodyn";

/// Where the scenario sits in the FMU.
pub const SCENARIO_RESOURCE: &str = "scenario.toml";

/// FMI version implemented.
pub const FMI_VERSION: &str = "2.0";

/// A variable of Real type, in value-reference order: the inputs, the outputs, then the
/// Real parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RealVar {
    /// Input `i` of [`INPUTS`].
    Input(usize),
    /// Output `i` of [`Interface::outputs`].
    Output(usize),
    /// Parameter `i` of [`Interface::parameters`].
    Parameter(usize),
}

/// The variable table of one scenario.
#[derive(Debug, Clone)]
pub struct Variables {
    /// Inputs, outputs and parameters.
    pub interface: Interface,
    /// Real value reference → variable.
    pub reals: Vec<RealVar>,
    /// Integer value reference → index of an integer parameter in `interface.parameters`.
    pub integers: Vec<usize>,
}

impl Variables {
    /// The variables of `sc`.
    pub fn of(sc: &Scenario) -> Result<Self, ParamErrors> {
        let interface = Interface::of(sc)?;
        let mut reals: Vec<RealVar> = interface
            .inputs
            .iter()
            .map(|&i| RealVar::Input(i))
            .collect();
        reals.extend((0..interface.outputs.len()).map(RealVar::Output));
        let mut integers = Vec::new();
        for (i, (_, v)) in interface.parameters.iter().enumerate() {
            match v {
                ParamValue::Real(_) => reals.push(RealVar::Parameter(i)),
                ParamValue::Integer(_) => integers.push(i),
            }
        }
        Ok(Self {
            interface,
            reals,
            integers,
        })
    }
}

/// The scenario an FMU carries (`resources/scenario.toml`): every parameter of `sc` and its
/// run options written out (as `parameters.toml`), so that the FMU does not depend on the
/// presets of the motodyn version that reads it.
pub fn scenario_text(sc: &Scenario) -> Result<String, String> {
    let body = toml::to_string(&sc.to_table()).map_err(|e| e.to_string())?;
    Ok(format!(
        "# the scenario of this FMU: every parameter and its run options (`motodyn run` on\n\
         # this file runs the same vehicle; the FMU's inputs replace its rider and road)\n\
         format = {}\n{body}",
        motodyn::scenario::FORMAT_VERSION
    ))
}

/// The GUID of an FMU carrying `scenario_text`: a 128-bit FNV-1a hash of the text and of
/// motodyn's version, written as a GUID.
pub fn guid(scenario_text: &str) -> String {
    let mut h: u128 = 0x6c62272e07bb014262b821756295c58d;
    let prime: u128 = 0x0000000001000000000000000000013B;
    for b in env!("CARGO_PKG_VERSION")
        .bytes()
        .chain([0u8])
        .chain(scenario_text.bytes())
    {
        h ^= b as u128;
        h = h.wrapping_mul(prime);
    }
    let x = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// An FMI unit for one of motodyn's units: its name in the model description and its SI base
/// units `(kg, m, s, A, rad, factor)`; `None` for a dimensionless quantity.
fn fmi_unit(unit: &str) -> Option<(&'static str, [i32; 5], f64)> {
    use std::f64::consts::PI;
    Some(match unit {
        "s" => ("s", [0, 0, 1, 0, 0], 1.0),
        "m" => ("m", [0, 1, 0, 0, 0], 1.0),
        "kg" => ("kg", [1, 0, 0, 0, 0], 1.0),
        "km/h" => ("km/h", [0, 1, -1, 0, 0], 1.0 / 3.6),
        "m/s" => ("m/s", [0, 1, -1, 0, 0], 1.0),
        "m/s²" => ("m/s2", [0, 1, -2, 0, 0], 1.0),
        "rad/s" => ("rad/s", [0, 0, -1, 0, 1], 1.0),
        "rpm" => ("rpm", [0, 0, -1, 0, 1], 2.0 * PI / 60.0),
        "N" => ("N", [1, 1, -2, 0, 0], 1.0),
        "N·m" => ("N.m", [1, 2, -2, 0, 0], 1.0),
        "J" => ("J", [1, 2, -2, 0, 0], 1.0),
        "W" => ("W", [1, 2, -3, 0, 0], 1.0),
        "V" => ("V", [1, 2, -3, -1, 0], 1.0),
        "A" => ("A", [0, 0, 0, 1, 0], 1.0),
        "g/s" => ("g/s", [1, 0, -1, 0, 0], 1e-3),
        "°" | "deg" => ("deg", [0, 0, 0, 0, 1], PI / 180.0),
        "%" => ("%", [0, 0, 0, 0, 0], 0.01),
        "kg·m²" => ("kg.m2", [1, 2, 0, 0, 0], 1.0),
        "m²" => ("m2", [0, 2, 0, 0, 0], 1.0),
        "kg/m³" => ("kg/m3", [1, -3, 0, 0, 0], 1.0),
        "mm" => ("mm", [0, 1, 0, 0, 0], 1e-3),
        "cm³" => ("cm3", [0, 3, 0, 0, 0], 1e-6),
        "Ah" => ("A.h", [0, 0, 1, 1, 0], 3600.0),
        "Ω" => ("Ohm", [1, 2, -3, -2, 0], 1.0),
        _ => return None,
    })
}

/// The unit of a scenario key from its name's suffix (`body.mass_kg` → kg), if it has one.
fn key_unit(key: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 22] = [
        ("_kg_m2", "kg·m²"),
        ("_kg_per_m3", "kg/m³"),
        ("_kg_m3", "kg/m³"),
        ("_m_per_s2", "m/s²"),
        ("_m_s2", "m/s²"),
        ("_km_per_h", "km/h"),
        ("_rad_s", "rad/s"),
        ("_m_s", "m/s"),
        ("_n_m", "N·m"),
        ("_m2", "m²"),
        ("_cm3", "cm³"),
        ("_mm", "mm"),
        ("_rpm", "rpm"),
        ("_deg", "°"),
        ("_ah", "Ah"),
        ("_ohm", "Ω"),
        ("_kg", "kg"),
        ("_w", "W"),
        ("_v", "V"),
        ("_a", "A"),
        ("_s", "s"),
        ("_m", "m"),
    ];
    SUFFIXES
        .iter()
        .find(|(s, _)| key.ends_with(s))
        .map(|(_, u)| *u)
}

/// `text` escaped for an XML attribute.
fn attr(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A Real as the XML schema's double (`INF`, `-INF`; shortest round-trip digits).
fn real(x: f64) -> String {
    if x == f64::INFINITY {
        "INF".into()
    } else if x == f64::NEG_INFINITY {
        "-INF".into()
    } else if x.is_nan() {
        "NaN".into()
    } else {
        format!("{x:?}")
    }
}

/// The `modelDescription.xml` of an FMU carrying `scenario_text` (parsed as `sc`), named
/// `model_name`.
pub fn model_description(
    scenario_text: &str,
    sc: &Scenario,
    model_name: &str,
) -> Result<String, ParamErrors> {
    let vars = Variables::of(sc)?;
    let it = &vars.interface;
    let mut units: Vec<(&str, [i32; 5], f64)> = Vec::new();
    let mut unit_attr = |u: &str| -> String {
        match fmi_unit(u) {
            Some(fu) => {
                if !units.iter().any(|x| x.0 == fu.0) {
                    units.push(fu);
                }
                format!(" unit=\"{}\"", attr(fu.0))
            }
            None => String::new(),
        }
    };
    let mut vars_xml = String::new();
    let mut index = 0usize; // 1-based index of each ScalarVariable
    let mut output_indices = Vec::new();
    let mut push = |xml: &mut String, body: String| {
        index += 1;
        xml.push_str(&body);
        index
    };
    for (vr, v) in vars.reals.iter().enumerate() {
        let body = match *v {
            RealVar::Input(i) => {
                let s = &INPUTS[i];
                let start = it.input_start.to_array()[i];
                format!(
                    "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"input\" variability=\"{}\">\n      <Real{} min=\"{}\" max=\"{}\" start=\"{}\"/>\n    </ScalarVariable>\n",
                    attr(s.name),
                    attr(s.meaning),
                    if s.discrete { "discrete" } else { "continuous" },
                    unit_attr(s.unit),
                    real(s.min),
                    real(s.max),
                    real(start)
                )
            }
            RealVar::Output(i) => {
                let o = &it.outputs[i];
                format!(
                    "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"output\" variability=\"continuous\" initial=\"calculated\">\n      <Real{}/>\n    </ScalarVariable>\n",
                    attr(&o.name),
                    attr(&o.meaning),
                    unit_attr(o.unit)
                )
            }
            RealVar::Parameter(i) => {
                let (k, v) = &it.parameters[i];
                let ParamValue::Real(x) = v else {
                    unreachable!("a Real parameter")
                };
                format!(
                    "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"scenario key {}\" causality=\"parameter\" variability=\"fixed\" initial=\"exact\">\n      <Real{} start=\"{}\"/>\n    </ScalarVariable>\n",
                    attr(k),
                    attr(k),
                    key_unit(k).map_or(String::new(), &mut unit_attr),
                    real(*x)
                )
            }
        };
        let at = push(&mut vars_xml, body);
        if matches!(v, RealVar::Output(_)) {
            output_indices.push(at);
        }
    }
    for (vr, &i) in vars.integers.iter().enumerate() {
        let (k, v) = &it.parameters[i];
        let ParamValue::Integer(x) = v else {
            unreachable!("an Integer parameter")
        };
        push(
            &mut vars_xml,
            format!(
                "    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"scenario key {}\" causality=\"parameter\" variability=\"fixed\" initial=\"exact\">\n      <Integer start=\"{x}\"/>\n    </ScalarVariable>\n",
                attr(k),
                attr(k)
            ),
        );
    }
    let mut units_xml = String::new();
    for (name, [kg, m, s, a, rad], factor) in &units {
        let mut base = String::new();
        for (n, e) in [("kg", kg), ("m", m), ("s", s), ("A", a), ("rad", rad)] {
            if *e != 0 {
                base.push_str(&format!(" {n}=\"{e}\""));
            }
        }
        if *factor != 1.0 {
            base.push_str(&format!(" factor=\"{}\"", real(*factor)));
        }
        units_xml.push_str(&format!(
            "    <Unit name=\"{}\">\n      <BaseUnit{base}/>\n    </Unit>\n",
            attr(name)
        ));
    }
    let structure: String = output_indices
        .iter()
        .map(|i| format!("      <Unknown index=\"{i}\"/>\n"))
        .collect();
    let run = &sc.run;
    Ok(format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="{FMI_VERSION}"
  modelName="{name}"
  guid="{guid}"
  description="motodyn: longitudinal dynamics of a motorcycle ({name}); inputs throttle, brakes, grade and friction scale; scenario in resources/{SCENARIO_RESOURCE}"
  author="motodyn"
  version="{version}"
  license="MIT OR Apache-2.0"
  generationTool="motodyn {version}"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="{MODEL_IDENTIFIER}"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
{units_xml}  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: bad inputs or parameters, solver failures"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logAll" description="every call the FMU logs"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="{stop}" tolerance="{tol}" stepSize="{step}"/>
  <ModelVariables>
{vars_xml}  </ModelVariables>
  <ModelStructure>
    <Outputs>
{structure}    </Outputs>
    <InitialUnknowns>
{structure}    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"#,
        name = attr(model_name),
        guid = guid(scenario_text),
        version = env!("CARGO_PKG_VERSION"),
        stop = real(run.duration_s),
        tol = real(run.rtol),
        step = real(run.output_interval_s),
    ))
}
