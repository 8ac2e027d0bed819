//! Escaping text for the markup the crate writes (HTML, SVG, KML, GPX): one home for the
//! entities.

/// Escapes `&`, `<`, `>` and `"`: text and double-quoted attribute values of HTML and XML.
pub fn escape(text: &str) -> String {
    escape_with(text, false)
}

/// As [`escape`], and `'` as `&apos;` (the SVG writer's: any attribute quoting).
pub fn escape_all(text: &str) -> String {
    escape_with(text, true)
}

fn escape_with(text: &str, apostrophe: bool) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' if apostrophe => s.push_str("&apos;"),
            c => s.push(c),
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entities() {
        assert_eq!(
            escape(r#"a<b & "c" 'd'>"#),
            "a&lt;b &amp; &quot;c&quot; 'd'&gt;"
        );
        assert_eq!(escape_all("'&amp;'"), "&apos;&amp;amp;&apos;");
    }
}
