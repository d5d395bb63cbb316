//! The parameter browser/editor: list, search, edit. Pure state and key handling; the
//! view draws it with the range and meaning from the parameter metadata, and the vehicle's
//! answer (accepted value, or refusal and why) is shown under the list.

use crossterm::event::{KeyCode, KeyEvent};

use crate::model::Gcs;

/// The browser's state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamBrowser {
    /// Case-insensitive name filter.
    pub filter: String,
    /// Whether keys go to the filter.
    pub searching: bool,
    /// Row selected among the filtered names.
    pub selected: usize,
    /// The value being typed, while editing.
    pub editing: Option<String>,
    /// The last set's outcome (text of the new value, or the refusal).
    pub last: Option<Result<String, String>>,
}

impl ParamBrowser {
    /// The names shown: the vehicle's, in its order, filtered.
    pub fn names(&self, gcs: &Gcs, sysid: u8) -> Vec<String> {
        let f = self.filter.to_ascii_uppercase();
        gcs.vehicle(sysid)
            .map(|v| v.params.names_in_order())
            .unwrap_or_default()
            .into_iter()
            .filter(|n| n.contains(&f))
            .collect()
    }

    /// The selected name, if any.
    pub fn current(&self, gcs: &Gcs, sysid: u8) -> Option<String> {
        let names = self.names(gcs, sysid);
        names
            .get(self.selected.min(names.len().saturating_sub(1)))
            .cloned()
    }

    /// A set ended.
    pub fn result(&mut self, r: Result<String, String>) {
        self.last = Some(r);
    }

    /// React to a key; `false` closes the browser.
    pub fn on_key(&mut self, key: KeyEvent, gcs: &mut Gcs, sysid: u8, now: f64) -> bool {
        if let Some(text) = &mut self.editing {
            match key.code {
                KeyCode::Esc => self.editing = None,
                KeyCode::Backspace => {
                    text.pop();
                }
                KeyCode::Char(c)
                    if (c.is_ascii_alphanumeric() || ".-+".contains(c)) && text.len() < 24 =>
                {
                    text.push(c)
                }
                KeyCode::Enter => {
                    let typed = text.clone();
                    self.editing = None;
                    match (typed.trim().parse::<f32>(), self.current(gcs, sysid)) {
                        (Ok(v), Some(name)) if v.is_finite() => {
                            match gcs.param_set(sysid, &name, v, now) {
                                Ok(_) => self.last = Some(Ok(format!("{name} = {v} sent…"))),
                                Err(e) => self.last = Some(Err(e.to_string())),
                            }
                        }
                        (_, None) => self.last = Some(Err("no parameter selected".into())),
                        _ => self.last = Some(Err(format!("{typed:?} is not a finite number"))),
                    }
                }
                _ => {}
            }
            return true;
        }
        if self.searching {
            match key.code {
                KeyCode::Enter | KeyCode::Esc => self.searching = false,
                KeyCode::Backspace => {
                    self.filter.pop();
                }
                KeyCode::Char(c) if c.is_ascii_graphic() && self.filter.len() < 16 => {
                    self.filter.push(c);
                    self.selected = 0;
                }
                _ => {}
            }
            return true;
        }
        let n = self.names(gcs, sysid).len();
        match key.code {
            KeyCode::Esc | KeyCode::Char('q') | KeyCode::Char('p') => return false,
            KeyCode::Up => self.selected = self.selected.saturating_sub(1),
            KeyCode::Down => self.selected = (self.selected + 1).min(n.saturating_sub(1)),
            KeyCode::PageUp => self.selected = self.selected.saturating_sub(10),
            KeyCode::PageDown => self.selected = (self.selected + 10).min(n.saturating_sub(1)),
            KeyCode::Char('/') => self.searching = true,
            KeyCode::Char('r') => {
                gcs.param_list(sysid, now);
                gcs.param_metadata(sysid, now);
                self.last = Some(Ok("reloading the parameter list…".into()));
            }
            KeyCode::Enter | KeyCode::Char('e') => {
                if let Some(name) = self.current(gcs, sysid) {
                    let v = gcs
                        .vehicle(sysid)
                        .and_then(|v| v.params.values.get(&name))
                        .map(|p| p.value.to_string())
                        .unwrap_or_default();
                    self.editing = Some(v);
                }
            }
            _ => {}
        }
        true
    }
}
