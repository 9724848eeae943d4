// Custom Blockly fields.
import * as Blockly from 'blockly/core';

/** The text a search problem's empty hint shows, so that the field is easy to find. */
export const HINT_PLACEHOLDER = 'click to write a hint';

/** A text field that shows a placeholder while it is empty (its value stays ''). */
export class FieldHint extends Blockly.FieldTextInput {
  static override fromJson(options: Blockly.FieldTextInputFromJsonConfig): FieldHint {
    return new FieldHint(options.text ?? '', undefined, options);
  }

  protected override getText_(): string | null {
    const editing = super.getText_();
    if (editing !== null) return editing;
    return this.getValue() ? null : HINT_PLACEHOLDER;
  }

  protected override render_(): void {
    super.render_();
    this.textElement_?.classList.toggle('craft-placeholder', !this.getValue() && !this.isBeingEdited_);
  }
}
