//! The one-line editor of a [`Prompt`]: a cursor and an optional whole-text selection, edited
//! as a shell line (readline's emacs keys, [`LineEdit`]).
//!
//! A field's prompt opens with its old value selected ([`Prompt::preselected`]): the first
//! typed character replaces it, Backspace / Delete / Ctrl-U / Ctrl-K / Ctrl-W delete it, and a
//! cursor key (← → Home End) deselects it and keeps it for editing. Path prompts open with the
//! cursor after the offered text ([`Prompt::new`]). The cursor counts characters, not bytes,
//! and every operation clamps it to the text first, so a front end that replaces
//! [`Prompt::buffer`] (a GUI text box, a file dialog) cannot make it point past the end.

use super::{LineEdit, Prompt, PromptTarget};

/// Byte offset of character `i` of `s` (its length past the end).
fn byte_at(s: &str, i: usize) -> usize {
    s.char_indices().nth(i).map_or(s.len(), |(b, _)| b)
}

/// A word of a path or of a list of numbers ends at a space or a `/`.
fn is_separator(c: char) -> bool {
    c.is_whitespace() || c == '/'
}

impl Prompt {
    /// A prompt offering `text`, the cursor after it, nothing selected.
    pub fn new(target: PromptTarget, title: impl Into<String>, text: impl Into<String>) -> Self {
        let buffer = text.into();
        Self {
            target,
            title: title.into(),
            cursor: buffer.chars().count(),
            buffer,
            selected: false,
        }
    }

    /// A prompt on an old value `text`, selected so that typing replaces it.
    pub fn preselected(
        target: PromptTarget,
        title: impl Into<String>,
        text: impl Into<String>,
    ) -> Self {
        let mut p = Self::new(target, title, text);
        p.selected = !p.buffer.is_empty();
        p
    }

    /// The cursor, clamped to the text (in characters).
    pub fn cursor(&self) -> usize {
        self.cursor.min(self.buffer.chars().count())
    }

    /// Replace the whole text; the cursor goes after it, nothing selected.
    pub fn set_text(&mut self, text: impl Into<String>) {
        self.buffer = text.into();
        self.cursor = self.buffer.chars().count();
        self.selected = false;
    }

    /// Delete the selection, if any (true when there was one).
    fn delete_selection(&mut self) -> bool {
        if !self.selected {
            return false;
        }
        self.selected = false;
        self.buffer.clear();
        self.cursor = 0;
        true
    }

    /// Delete the characters `from..to` (character positions, `from ≤ to`).
    fn delete_range(&mut self, from: usize, to: usize) {
        let (a, b) = (byte_at(&self.buffer, from), byte_at(&self.buffer, to));
        self.buffer.replace_range(a..b, "");
        self.cursor = from;
    }

    /// Type `c` at the cursor (replacing the selection).
    pub fn insert(&mut self, c: char) {
        if c.is_control() {
            return;
        }
        self.delete_selection();
        let at = self.cursor();
        let b = byte_at(&self.buffer, at);
        self.buffer.insert(b, c);
        self.cursor = at + 1;
    }

    /// Backspace: the character before the cursor (or the selection).
    pub fn backspace(&mut self) {
        if self.delete_selection() {
            return;
        }
        let at = self.cursor();
        if at > 0 {
            self.delete_range(at - 1, at);
        }
    }

    /// Apply one editing key.
    pub fn edit(&mut self, e: LineEdit) {
        let len = self.buffer.chars().count();
        let at = self.cursor();
        match e {
            LineEdit::Left | LineEdit::Home if self.selected => {
                self.selected = false;
                self.cursor = 0;
            }
            LineEdit::Right | LineEdit::End if self.selected => {
                self.selected = false;
                self.cursor = len;
            }
            LineEdit::Left => self.cursor = at.saturating_sub(1),
            LineEdit::Right => self.cursor = (at + 1).min(len),
            LineEdit::Home => self.cursor = 0,
            LineEdit::End => self.cursor = len,
            _ if self.delete_selection() => {}
            LineEdit::Delete => {
                if at < len {
                    self.delete_range(at, at + 1);
                }
            }
            LineEdit::KillToStart => self.delete_range(0, at),
            LineEdit::KillToEnd => self.delete_range(at, len),
            LineEdit::KillWord => {
                let chars: Vec<char> = self.buffer.chars().collect();
                let mut from = at;
                while from > 0 && is_separator(chars[from - 1]) {
                    from -= 1;
                }
                while from > 0 && !is_separator(chars[from - 1]) {
                    from -= 1;
                }
                self.delete_range(from, at);
            }
        }
    }
}
