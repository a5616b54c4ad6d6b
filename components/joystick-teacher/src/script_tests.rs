//! Script parsing, its errors, and playback.

use super::*;

fn err(text: &str, file: &str) -> String {
    parse_script(text, file).unwrap_err().to_string()
}

#[test]
fn toml_script_parses_every_kind() {
    let text = r#"
# a comment
[[event]]
t = 0.5
button = "right_trigger"
pressed = true

[[event]]
t = 1.0
axis = "left_stick_y"
value = 0.6

[[event]]
t = 2.0
tap = "a"

[[event]]
t = 2.01
tap = "dpad_up"
tap_s = 0.2

[[event]]
t = 3.0
connected = false
"#;
    let evs = parse_script(text, "s.toml").unwrap();
    let expect = vec![
        TimedEvent {
            t_us: 500_000,
            event: PadEvent::Button {
                button: Button::RightTrigger,
                pressed: true,
            },
        },
        TimedEvent {
            t_us: 1_000_000,
            event: PadEvent::Axis {
                axis: Axis::LeftStickY,
                value: 0.6,
            },
        },
        TimedEvent {
            t_us: 2_000_000,
            event: PadEvent::Button {
                button: Button::South,
                pressed: true,
            },
        },
        TimedEvent {
            t_us: 2_010_000,
            event: PadEvent::Button {
                button: Button::DpadUp,
                pressed: true,
            },
        },
        TimedEvent {
            t_us: 2_050_000,
            event: PadEvent::Button {
                button: Button::South,
                pressed: false,
            },
        },
        TimedEvent {
            t_us: 2_210_000,
            event: PadEvent::Button {
                button: Button::DpadUp,
                pressed: false,
            },
        },
        TimedEvent {
            t_us: 3_000_000,
            event: PadEvent::Disconnected,
        },
    ];
    assert_eq!(evs, expect);
}

#[test]
fn csv_script_parses_the_same() {
    let text = "t,kind,control,value\n# comment\n0.5,button,right_trigger,1\n1.0, axis, left_stick_y, 0.6\n2.0,tap,south,\n2.5,button,right_trigger,released\n3.0,disconnect\n3.5,connect,,\n";
    let evs = parse_script(text, "s.csv").unwrap();
    assert_eq!(evs.len(), 7);
    assert_eq!(
        evs[1].event,
        PadEvent::Axis {
            axis: Axis::LeftStickY,
            value: 0.6
        }
    );
    assert_eq!(
        evs[3],
        TimedEvent {
            t_us: 2_050_000,
            event: PadEvent::Button {
                button: Button::South,
                pressed: false
            }
        }
    );
    assert_eq!(
        evs[4].event,
        PadEvent::Button {
            button: Button::RightTrigger,
            pressed: false
        }
    );
    assert_eq!(evs[5].event, PadEvent::Disconnected);
    assert_eq!(evs[6].event, PadEvent::Connected);
}

#[test]
fn toml_errors_name_file_line_and_field() {
    let e = err(
        "[[event]]\nt = 1.0\nbutton = \"turbo\"\npressed = true\n",
        "teach.toml",
    );
    assert!(
        e.starts_with("teach.toml:1: field `button`: unknown button \"turbo\""),
        "{e}"
    );
    let e = err(
        "[[event]]\nt = 1.0\naxis = \"left_stick_x\"\nvalue = 0.1\n\n[[event]]\nt = 0.5\nconnected = true\n",
        "teach.toml",
    );
    assert!(e.starts_with("teach.toml:6: field `t`"), "{e}");
    let e = err(
        "[[event]]\nt = 1.0\naxis = \"left_stick_x\"\nvalue = 1.5\n",
        "teach.toml",
    );
    assert!(e.starts_with("teach.toml:1: field `value`"), "{e}");
    let e = err("[[event]]\nt = 1.0\nbutton = \"south\"\n", "teach.toml");
    assert!(e.contains("field `pressed`: missing"), "{e}");
    let e = err(
        "[[event]]\nt = 1.0\nbutton = \"south\"\npressed = true\ntap = \"east\"\n",
        "teach.toml",
    );
    assert!(e.contains("exactly one of"), "{e}");
    let e = err(
        "[[event]]\nt = 1.0\ntap = \"east\"\nvalue = 0.3\n",
        "teach.toml",
    );
    assert!(e.contains("field `value`: only allowed with `axis`"), "{e}");
    // Unknown keys and syntax errors come from the TOML parser, with their line.
    let e = err("\n\n[[event]]\nt = 1.0\nbuton = \"south\"\n", "teach.toml");
    assert!(
        e.starts_with("teach.toml:5: ") && e.contains("buton"),
        "{e}"
    );
    let e = err("[[event]]\nt = \n", "teach.toml");
    assert!(e.starts_with("teach.toml:2: "), "{e}");
    let e = err(
        "[[event]]\nbutton = \"south\"\npressed = true\n",
        "teach.toml",
    );
    assert!(e.contains("teach.toml:1: ") && e.contains("`t`"), "{e}");
}

#[test]
fn csv_errors_name_file_line_and_field() {
    let e = err("0.5,button,south,1\nabc,button,south,1\n", "t.csv");
    assert_eq!(e, "t.csv:2: field `t`: \"abc\" is not a number");
    let e = err("0.5,press,south,1\n", "t.csv");
    assert!(e.starts_with("t.csv:1: field `kind`"), "{e}");
    let e = err("0.5,button,turbo,1\n", "t.csv");
    assert!(e.starts_with("t.csv:1: field `control`"), "{e}");
    let e = err("0.5,button,south,maybe\n", "t.csv");
    assert!(e.starts_with("t.csv:1: field `value`"), "{e}");
    let e = err("0.5,axis,right_trigger,-0.5\n", "t.csv");
    assert!(e.starts_with("t.csv:1: field `value`"), "{e}");
    let e = err("1.0,connect\n0.5,disconnect\n", "t.csv");
    assert!(e.starts_with("t.csv:2: field `t`"), "{e}");
    let e = err("0.5\n", "t.csv");
    assert!(e.starts_with("t.csv:1: expected"), "{e}");
    let e = err("-1,connect\n", "t.csv");
    assert!(e.starts_with("t.csv:1: field `t`"), "{e}");
    assert!(err("", "t.json").contains("unknown script format"));
}

#[test]
fn playback_is_relative_to_the_first_poll() {
    let evs = parse_script("0.0,button,south,1\n0.1,button,south,0\n", "s.csv").unwrap();
    let mut src = ScriptSource::new("s.csv", evs);
    let mut out = Vec::new();
    src.poll(5_000_000, &mut out);
    assert_eq!(
        out,
        vec![
            PadEvent::Connected,
            PadEvent::Button {
                button: Button::South,
                pressed: true
            }
        ]
    );
    out.clear();
    src.poll(5_099_999, &mut out);
    assert!(out.is_empty());
    src.poll(5_100_000, &mut out);
    assert_eq!(
        out,
        vec![PadEvent::Button {
            button: Button::South,
            pressed: false
        }]
    );
    assert!(src.finished());
}
