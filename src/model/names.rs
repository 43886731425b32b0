//! Which names and texts a model file may hold: the ones that reach an
//! FMU's `modelDescription.xml` must be representable there.
//!
//! - **Exciter names** (and bundle names, which name the per-fibre
//!   exciters `<bundle>.<k>`) become components of the structured variable
//!   names `excitation.<exciter>` and `activation.<exciter>`
//!   ([`crate::fmi::variables::exciter_component`]): each `.`-separated
//!   part is an identifier, an array index or a quoted name, whose
//!   characters FMI 2.0's structured naming convention (its `q-char` set,
//!   which fmpy's `validate_fmu` checks too) limits to printable ASCII:
//!   letters, digits, space and punctuation, with `'`, `"`, `\` and `?`
//!   as escapes: of printable ASCII only the backquote `` ` `` is left
//!   out. A part cannot be empty (`''` is not a name), so a name cannot be
//!   empty, start or end with `.`, or hold `..`.
//! - **Frame names** prefix the frames' port variables
//!   (`<frame>.position.x` …) and must be identifiers ([`is_identifier`],
//!   which also decides which structured-name parts need no quotes and
//!   which FMU names are C identifiers).
//! - **Descriptions** are free text in XML attributes. XML 1.0 cannot hold
//!   the control characters U+0000–U+001F other than tab, line feed and
//!   carriage return, nor U+FFFE and U+FFFF, not even escaped.

/// Whether `s` is an identifier: an ASCII letter or `_`, then letters,
/// digits and `_` (a C identifier, and a structured name's part that
/// needs no quotes).
pub fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Why `name` cannot name an exciter (see the module documentation).
pub fn exciter_name_error(name: &str) -> Option<String> {
    if let Some(c) = name
        .chars()
        .find(|&c| !(c == ' ' || c.is_ascii_graphic()) || c == '`')
    {
        return Some(format!(
            "the name holds {c:?}: an exciter name becomes an FMI structured variable name, which allows printable ASCII other than '`'"
        ));
    }
    if name.split('.').any(str::is_empty) {
        return Some(
            "the name is empty, starts or ends with '.' or holds \"..\": each '.'-separated part of an exciter name becomes a part of an FMI structured variable name and cannot be empty"
                .into(),
        );
    }
    None
}

/// Why `text` cannot be a description in an XML attribute.
pub fn text_error(text: &str) -> Option<String> {
    let illegal = |c: char| {
        (c < ' ' && !matches!(c, '\t' | '\n' | '\r')) || matches!(c, '\u{FFFE}' | '\u{FFFF}')
    };
    text.chars().find(|&c| illegal(c)).map(|c| {
        format!("the text holds the character {c:?}, which XML (modelDescription.xml) cannot hold")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exciter_names_are_printable_ascii_with_nonempty_parts() {
        for ok in [
            "long_sa",
            "long_rp.3",
            "GG.A",
            "a b",
            "it's",
            "x<&\"'>\\?",
            "T~1",
        ] {
            assert_eq!(exciter_name_error(ok), None, "{ok:?}");
        }
        for bad in [
            "",
            ".",
            "a.",
            ".a",
            "a..b",
            "a\u{1}b",
            "génio",
            "tab\there",
            "x`y",
        ] {
            assert!(exciter_name_error(bad).is_some(), "{bad:?}");
        }
    }

    #[test]
    fn descriptions_hold_what_xml_can() {
        assert_eq!(text_error("A tongue.\nLine two,\ttab; «Unicode» ✓"), None);
        for bad in ["a\u{0}b", "a\u{1}b", "\u{1F}", "\u{FFFE}", "x\u{FFFF}"] {
            assert!(text_error(bad).is_some(), "{bad:?}");
        }
    }
}
