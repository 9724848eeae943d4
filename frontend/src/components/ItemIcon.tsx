import { iconSvg } from './icons';
import { itemLabel } from '../craft/items';

interface ItemIconProps {
  item: string;
  /** Pixels; the icon is square. */
  size?: number;
  /** Show the label next to the picture. */
  label?: boolean;
  className?: string;
  /** Screen-reader text: the label by default; '' when the label is already visible nearby. */
  alt?: string;
}

/** The picture of an item (and optionally its label). */
export function ItemIcon({ item, size = 28, label = false, className, alt }: ItemIconProps) {
  const name = itemLabel(item);
  const picture = (
    <span
      className="item-icon"
      style={{ width: size, height: size }}
      role={label || alt === '' ? undefined : 'img'}
      aria-label={label || alt === '' ? undefined : (alt ?? name)}
      aria-hidden={label || alt === '' ? true : undefined}
      // Our own constant SVG markup (see icons.ts), never user input.
      dangerouslySetInnerHTML={{ __html: iconSvg(item, size) }}
    />
  );
  if (!label) return className ? <span className={className}>{picture}</span> : picture;
  return (
    <span className={`item-chip ${className ?? ''}`.trim()} data-item={item}>
      {picture}
      <span className="item-chip-label">{name}</span>
    </span>
  );
}
