// Item pictures: one flat SVG per CraftLite item, drawn on a 32×32 grid with a shared palette
// and outline so that they read as one set. The same markup is used by React (ItemIcon) and,
// as data: URIs, by Blockly's dropdowns (which can only show images).
import { itemLabel } from '../craft/items';

const O = '#2f2a24'; // outline
const S = `stroke="${O}" stroke-width="1.3" stroke-linejoin="round"`;

export const PALETTE = {
  bark: '#9a6232',
  barkDark: '#6e4420',
  woodLight: '#dca46a',
  woodMid: '#c98c50',
  stone: '#9aa5b1',
  stoneDark: '#7b8692',
  stoneLight: '#ccd4dc',
  white: '#f6f3ec',
  green: '#5aa545',
  greenLight: '#79c15c',
  greenDark: '#3f8535',
  sand: '#e8c872',
  sandDark: '#c09a3e',
  orange: '#f08a24',
  yellow: '#ffd23f',
  red: '#d9452b',
  brick: '#b5452f',
  brickDark: '#8a3120',
  brickLight: '#d46a4f',
  clay: '#c8643b',
  iron: '#b8c4ce',
  ironDark: '#8c9aa7',
  glass: '#bfe6f6',
  purple: '#7e6bc4',
  purpleLight: '#a596e0',
  blue: '#3f7fc1',
  blueDark: '#2d639c',
  copper: '#d9822b',
} as const;
const P = PALETTE;

function gearTeeth(): string {
  let out = '';
  for (let k = 0; k < 8; k++) {
    out += `<rect x="13.8" y="2.6" width="4.4" height="6" rx="0.9" fill="${P.ironDark}" ${S} transform="rotate(${k * 45} 16 16)"/>`;
  }
  return out;
}

function pinwheelBlades(): string {
  const colours = [P.red, P.yellow, P.blue, P.green];
  return colours
    .map(
      (c, k) =>
        `<path d="M16 12 V3.2 C19.5 3.2 22 5.5 22.5 8.5 Z" fill="${c}" ${S} transform="rotate(${k * 90} 16 12)"/>`,
    )
    .join('');
}

/** The inner markup of each item's icon, in a 0 0 32 32 viewBox. */
export const ICON_BODIES: Record<string, string> = {
  wood: `
    <rect x="3.5" y="10.5" width="22" height="12" rx="3" fill="${P.bark}" ${S}/>
    <path d="M7 14.5h10M9 18.5h9" stroke="${P.barkDark}" stroke-width="1.3" stroke-linecap="round"/>
    <ellipse cx="25" cy="16.5" rx="4" ry="6" fill="${P.woodLight}" ${S}/>
    <ellipse cx="25" cy="16.5" rx="1.9" ry="3" fill="none" stroke="${P.bark}" stroke-width="1.1"/>`,
  stone: `
    <path d="M4.5 23 L8 12 L15 6.5 L24 8.5 L28 18 L25 25.5 L11 26.5 Z" fill="${P.stone}" ${S}/>
    <path d="M16.5 26 L20 17.5 L27.5 18.5 L25 25.3 Z" fill="${P.stoneDark}"/>
    <path d="M10 13.5 L15 9.5 L20.5 10.5" fill="none" stroke="${P.stoneLight}" stroke-width="1.8" stroke-linecap="round"/>
    <path d="M4.5 23 L8 12 L15 6.5 L24 8.5 L28 18 L25 25.5 L11 26.5 Z" fill="none" ${S}/>`,
  wool: `
    <circle cx="10" cy="19.5" r="5" fill="${P.white}" ${S}/>
    <circle cx="11.5" cy="12.5" r="5" fill="${P.white}" ${S}/>
    <circle cx="19.5" cy="11" r="5.5" fill="${P.white}" ${S}/>
    <circle cx="23" cy="18.5" r="5" fill="${P.white}" ${S}/>
    <circle cx="16" cy="20.5" r="6" fill="${P.white}" ${S}/>
    <path d="M13.5 19 C14.5 17.5 17 17.5 18 19" fill="none" stroke="#cfc6b6" stroke-width="1.2" stroke-linecap="round"/>`,
  grass: `
    <path d="M9 27 C9 20 7.5 15 4 10.5 C9 13.5 12.5 19 12.5 27 Z" fill="${P.green}" ${S}/>
    <path d="M13 27 C13 18 14 11 16 4.5 C18 11 19 18 19 27 Z" fill="${P.greenLight}" ${S}/>
    <path d="M19.5 27 C19.5 20 23 14 28 10.5 C25 16 23 21 23 27 Z" fill="${P.greenDark}" ${S}/>
    <path d="M4.5 27.2 H27.5" stroke="${O}" stroke-width="1.6" stroke-linecap="round"/>`,
  wood_plank: `
    <rect x="3.5" y="7.5" width="25" height="7.5" rx="1.3" fill="${P.woodLight}" ${S}/>
    <rect x="3.5" y="17" width="25" height="7.5" rx="1.3" fill="${P.woodMid}" ${S}/>
    <path d="M7 11.2h7.5M18 10.4h7M7 20.7h9.5M19.5 21.5h5.5" stroke="${P.bark}" stroke-width="1.1" stroke-linecap="round"/>`,
  string: `
    <path d="M21 20 C27 20 28.5 25 25 28" fill="none" stroke="${O}" stroke-width="1.4" stroke-linecap="round"/>
    <rect x="11" y="8.5" width="10" height="15" fill="#eadcbc" ${S}/>
    <path d="M11 11.5h10M11 14.5h10M11 17.5h10M11 20.5h10" stroke="#bca679" stroke-width="1"/>
    <rect x="8.5" y="5" width="15" height="3.5" rx="1" fill="${P.bark}" ${S}/>
    <rect x="8.5" y="23.5" width="15" height="3.5" rx="1" fill="${P.bark}" ${S}/>`,
  sand: `
    <path d="M3 25.5 C7 14.5 11.5 11 16 11 C20.5 11 25 14.5 29 25.5 Z" fill="${P.sand}" ${S}/>
    <g fill="${P.sandDark}">
      <circle cx="12" cy="18" r="0.9"/><circle cx="17" cy="15" r="0.9"/><circle cx="20.5" cy="20" r="0.9"/>
      <circle cx="14.5" cy="22.5" r="0.9"/><circle cx="23.5" cy="23" r="0.9"/><circle cx="8.5" cy="22.5" r="0.9"/>
    </g>`,
  fire: `
    <path d="M16 3.5 C18.5 9 24.5 11 24.5 19 C24.5 24.5 20.8 28.5 16 28.5 C11.2 28.5 7.5 24.5 7.5 19 C7.5 14 11.5 12.5 12 7.5 C14 9.5 14.5 11.5 14.5 13 C15.5 10.5 16.5 7.5 16 3.5 Z" fill="${P.orange}" ${S}/>
    <path d="M16 14.5 C17.5 18 20.5 19 20.5 22.5 C20.5 25.3 18.4 27.3 16 27.3 C13.6 27.3 11.5 25.3 11.5 22.5 C11.5 20 13.8 19.5 14.5 17 C15.3 18.3 15.8 16.5 16 14.5 Z" fill="${P.yellow}"/>`,
  wood_stick: `
    <path d="M7 26 L25 6" stroke="${O}" stroke-width="5.2" stroke-linecap="round"/>
    <path d="M7 26 L25 6" stroke="${P.woodMid}" stroke-width="2.6" stroke-linecap="round"/>
    <path d="M14.5 17.7 L11.3 16.6" stroke="${O}" stroke-width="1.3" stroke-linecap="round"/>`,
  cloth: `
    <path d="M5.5 6.5 H26.5 V22 C23.5 25 21 21 18 24 C15 27 13 22 10 25 C8 26.5 6.5 25.5 5.5 24 Z" fill="${P.purple}" ${S}/>
    <path d="M5.5 11 H26.5 M5.5 15 H26.5" stroke="${P.purpleLight}" stroke-width="1.6"/>
    <path d="M8 8.7h2M12 8.7h2M16 8.7h2M20 8.7h2M24 8.7h1" stroke="${P.white}" stroke-width="1" stroke-linecap="round"/>
    <path d="M5.5 6.5 H26.5 V22 C23.5 25 21 21 18 24 C15 27 13 22 10 25 C8 26.5 6.5 25.5 5.5 24 Z" fill="none" ${S}/>`,
  paper: `
    <path d="M7.5 3.5 H20 L25.5 9 V28.5 H7.5 Z" fill="#ffffff" ${S}/>
    <path d="M20 3.5 V9 H25.5 Z" fill="#e4e0d4" ${S}/>
    <path d="M11 14h11M11 18h11M11 22h7.5" stroke="#8fa6c0" stroke-width="1.4" stroke-linecap="round"/>`,
  glass: `
    <rect x="6" y="4.5" width="20" height="23" rx="1.5" fill="${P.glass}" ${S}/>
    <path d="M10 12.5 L15.5 7 M10 19 L22 7 M17 24.5 L22.5 19" stroke="#ffffff" stroke-width="1.9" stroke-linecap="round"/>`,
  iron: `
    <path d="M3.5 24 L8 14.5 H24 L28.5 24 Z" fill="${P.ironDark}" ${S}/>
    <path d="M8 14.5 L11 10 H21 L24 14.5 Z" fill="#dde4ea" ${S}/>
    <path d="M8.5 21 H15" stroke="#dde4ea" stroke-width="1.5" stroke-linecap="round"/>`,
  pickaxe: `
    <path d="M8 27.5 L20.5 10" stroke="${O}" stroke-width="5" stroke-linecap="round"/>
    <path d="M8 27.5 L20.5 10" stroke="${P.woodMid}" stroke-width="2.5" stroke-linecap="round"/>
    <path d="M4.5 14.5 C8 6.5 18 2.5 27.5 7.5 L26.5 10.5 C19 7.5 11 9 6.5 15.5 Z" fill="${P.stone}" ${S}/>
    <path d="M9 11 C13 8 18 7 22.5 7.5" fill="none" stroke="${P.stoneLight}" stroke-width="1.3" stroke-linecap="round"/>`,
  stone_mill: `
    <circle cx="16" cy="16" r="12" fill="${P.stone}" ${S}/>
    <circle cx="16" cy="16" r="7.5" fill="none" stroke="${P.stoneDark}" stroke-width="1.2"/>
    <path d="M16 4.5v4M16 23.5v4M4.5 16h4M23.5 16h4M7.9 7.9l2.8 2.8M21.3 21.3l2.8 2.8M7.9 24.1l2.8-2.8M21.3 10.7l2.8-2.8" stroke="${P.stoneDark}" stroke-width="1.4"/>
    <circle cx="16" cy="16" r="2.8" fill="#4a525a" ${S}/>`,
  clay: `
    <path d="M6 20.5 C3.5 14.5 9 9 15 10 C19 6 27.5 8.5 26.5 15 C29.5 19.5 25.5 25.5 19.5 24.5 C15.5 27.5 8 26.5 6 20.5 Z" fill="${P.clay}" ${S}/>
    <path d="M10.5 14.5 C12.5 12.5 15.5 12.3 17 13.3" fill="none" stroke="#e69a76" stroke-width="1.7" stroke-linecap="round"/>
    <path d="M17 20 C19 21.5 22 21 23 19" fill="none" stroke="#9c4424" stroke-width="1.2" stroke-linecap="round"/>`,
  gear: `
    ${gearTeeth()}
    <circle cx="16" cy="16" r="9.6" fill="${P.ironDark}" ${S}/>
    <circle cx="16" cy="16" r="6.3" fill="none" stroke="#6f7d8a" stroke-width="1.2"/>
    <circle cx="16" cy="16" r="3.2" fill="#ffffff" ${S}/>`,
  wire: `
    <path d="M3.5 16 C3.5 11 8.5 11 8.5 16 C8.5 21 13.5 21 13.5 16 C13.5 11 18.5 11 18.5 16 C18.5 21 23.5 21 23.5 16 C23.5 11 28.5 11 28.5 16" fill="none" stroke="${O}" stroke-width="4.4" stroke-linecap="round"/>
    <path d="M3.5 16 C3.5 11 8.5 11 8.5 16 C8.5 21 13.5 21 13.5 16 C13.5 11 18.5 11 18.5 16 C18.5 21 23.5 21 23.5 16 C23.5 11 28.5 11 28.5 16" fill="none" stroke="${P.copper}" stroke-width="2.2" stroke-linecap="round"/>`,
  brick: `
    <path d="M3.5 14 L8 9.5 H29 L24.5 14 Z" fill="${P.brickLight}" ${S}/>
    <path d="M24.5 14 L29 9.5 V20 L24.5 24.5 Z" fill="${P.brickDark}" ${S}/>
    <rect x="3.5" y="14" width="21" height="10.5" fill="${P.brick}" ${S}/>
    <path d="M6.5 17.5h5" stroke="${P.brickLight}" stroke-width="1.3" stroke-linecap="round"/>`,
  flour: `
    <path d="M11 8.5 L12.5 3.5 L16 7 L19.5 3.5 L21 8.5" fill="${P.white}" ${S}/>
    <path d="M9.5 9 C7 14 6 20 7 27.5 H25 C26 20 25 14 22.5 9 Z" fill="${P.white}" ${S}/>
    <path d="M9.7 10.3 H22.3" stroke="${P.sandDark}" stroke-width="2.2"/>
    <path d="M16 25 V15.5" stroke="${P.sandDark}" stroke-width="1.3" stroke-linecap="round"/>
    <g fill="${P.sand}" stroke="${P.sandDark}" stroke-width="0.8">
      <ellipse cx="14.3" cy="18" rx="1.6" ry="1" transform="rotate(35 14.3 18)"/>
      <ellipse cx="17.7" cy="18" rx="1.6" ry="1" transform="rotate(-35 17.7 18)"/>
      <ellipse cx="14.3" cy="21" rx="1.6" ry="1" transform="rotate(35 14.3 21)"/>
      <ellipse cx="17.7" cy="21" rx="1.6" ry="1" transform="rotate(-35 17.7 21)"/>
    </g>`,
  oven: `
    <path d="M3.5 27 V17 C3.5 9 9.5 4.5 16 4.5 C22.5 4.5 28.5 9 28.5 17 V27 Z" fill="${P.brick}" ${S}/>
    <path d="M6 13h5M21 13h5M9.5 8.5h4.5M18.5 8.5h4M5 20h3.5M24 20h3" stroke="${P.brickLight}" stroke-width="1.3" stroke-linecap="round"/>
    <path d="M10 27 V19.5 C10 15.5 12.8 13.5 16 13.5 C19.2 13.5 22 15.5 22 19.5 V27 Z" fill="#3b2f28" ${S}/>
    <path d="M16 18.5 C17.2 20.5 19 21.3 19 23.7 C19 25.3 17.6 26.5 16 26.5 C14.4 26.5 13 25.3 13 23.7 C13 21.7 15 21.2 16 18.5 Z" fill="${P.orange}"/>
    <path d="M2.5 27.2 H29.5" stroke="${O}" stroke-width="1.6" stroke-linecap="round"/>`,
  bread: `
    <path d="M3.5 21 C3.5 13 9 9.5 16 9.5 C23 9.5 28.5 13 28.5 21 C28.5 24 26.5 25.5 24 25.5 H8 C5.5 25.5 3.5 24 3.5 21 Z" fill="#d99a4e" ${S}/>
    <path d="M9.5 15 L12.5 19.5 M15 13.5 L18 18 M20.5 14 L23.5 18.5" stroke="#a8692b" stroke-width="1.6" stroke-linecap="round"/>
    <path d="M6.5 22.5 H25.5" stroke="#ecbd7c" stroke-width="1.3" stroke-linecap="round"/>`,
  book: `
    <rect x="7" y="4.5" width="19.5" height="23" rx="1.5" fill="${P.blue}" ${S}/>
    <rect x="7" y="4.5" width="4.5" height="23" rx="1" fill="${P.blueDark}" ${S}/>
    <rect x="14.5" y="9.5" width="9" height="4.5" rx="0.7" fill="${P.white}" ${S}/>
    <path d="M14.5 24.5 H26.5" stroke="${P.white}" stroke-width="1.3"/>`,
  bed: `
    <rect x="3.5" y="8" width="3.5" height="19" rx="1" fill="${P.bark}" ${S}/>
    <rect x="25" y="19" width="3.5" height="8" rx="1" fill="${P.bark}" ${S}/>
    <rect x="7" y="17.5" width="21.5" height="5" fill="${P.woodMid}" ${S}/>
    <path d="M12 12.5 H28.5 V19 H12 Z" fill="${P.purple}" ${S}/>
    <path d="M12 15 H28.5" stroke="${P.purpleLight}" stroke-width="1.3"/>
    <rect x="7.5" y="12.5" width="6" height="5" rx="2" fill="${P.white}" ${S}/>`,
  pinwheel: `
    <path d="M16 13 V29" stroke="${O}" stroke-width="3.8" stroke-linecap="round"/>
    <path d="M16 13 V29" stroke="${P.woodMid}" stroke-width="1.6" stroke-linecap="round"/>
    ${pinwheelBlades()}
    <circle cx="16" cy="12" r="1.8" fill="${P.white}" ${S}/>`,
  hut: `
    <rect x="8" y="16" width="16" height="11" fill="#d3ad68" ${S}/>
    <path d="M13.5 27 V21 C13.5 18.8 18.5 18.8 18.5 21 V27 Z" fill="${P.barkDark}" ${S}/>
    <path d="M2.5 18.5 L16 4.5 L29.5 18.5 Z" fill="${P.greenLight}" ${S}/>
    <path d="M9 15 L16 8 L23 15 M12.5 17.8 L16 14 L19.5 17.8" fill="none" stroke="${P.greenDark}" stroke-width="1.2" stroke-linecap="round"/>`,
  house: `
    <rect x="20.5" y="5" width="3.5" height="7" fill="${P.brickDark}" ${S}/>
    <rect x="6" y="15" width="20" height="12.5" fill="${P.brick}" ${S}/>
    <path d="M2.5 16.5 L16 5 L29.5 16.5 Z" fill="#5f6b76" ${S}/>
    <rect x="8.5" y="18.5" width="6" height="5" fill="${P.glass}" ${S}/>
    <rect x="18" y="19" width="5" height="8.5" fill="${P.barkDark}" ${S}/>`,
  light_bulb: `
    <path d="M16 2.8 C10.4 2.8 6.8 6.8 6.8 12 C6.8 15.6 8.9 17.6 10.9 19.6 C11.9 20.6 12 21.6 12 22.6 H20 C20 21.6 20.1 20.6 21.1 19.6 C23.1 17.6 25.2 15.6 25.2 12 C25.2 6.8 21.6 2.8 16 2.8 Z" fill="${P.yellow}" ${S}/>
    <path d="M13.5 16 L15 12.5 L16 16 L17 12.5 L18.5 16" fill="none" stroke="#b86e00" stroke-width="1.2" stroke-linejoin="round"/>
    <path d="M10.5 11 C10.8 8.8 12 7.3 14 6.6" fill="none" stroke="#fff4b8" stroke-width="1.7" stroke-linecap="round"/>
    <rect x="12" y="22.6" width="8" height="5.4" rx="1" fill="${P.stone}" ${S}/>
    <path d="M12 24.5h8M12 26.2h8" stroke="${P.stoneDark}" stroke-width="1"/>`,
  clock: `
    <circle cx="16" cy="16" r="12" fill="${P.blue}" ${S}/>
    <circle cx="16" cy="16" r="9.3" fill="${P.white}" ${S}/>
    <path d="M16 8v2M16 22v2M8 16h2M22 16h2" stroke="${O}" stroke-width="1.5" stroke-linecap="round"/>
    <path d="M16 16 V10.8 M16 16 L20 18.5" stroke="${O}" stroke-width="1.9" stroke-linecap="round"/>
    <circle cx="16" cy="16" r="1.3" fill="${O}"/>`,
};

const UNKNOWN_BODY = `
  <circle cx="16" cy="16" r="11" fill="#e6e3dc" ${S}/>
  <text x="16" y="21" text-anchor="middle" font-family="sans-serif" font-size="14" font-weight="700" fill="${O}">?</text>`;

export function iconBody(item: string): string {
  return ICON_BODIES[item] ?? UNKNOWN_BODY;
}

/** A standalone SVG document for `item` (size in CSS pixels). */
export function iconSvg(item: string, size = 32): string {
  return (
    `<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 32 32" width="${size}" height="${size}" aria-hidden="true" focusable="false">` +
    iconBody(item) +
    `</svg>`
  );
}

function dataUri(svg: string): string {
  return `data:image/svg+xml;charset=utf-8,${encodeURIComponent(svg.replace(/\s+/g, ' '))}`;
}

/** The icon as a data: URI (for <img> and Blockly image fields). */
export function iconDataUri(item: string, size = 32): string {
  return dataUri(iconSvg(item, size));
}

// Advance widths of Arial/Helvetica/Liberation Sans (metric-compatible) in em, for the
// characters of item labels; other fonts are a little wider, hence the slack below.
const EM: Record<string, number> = {
  a: 0.556, b: 0.556, c: 0.5, d: 0.556, e: 0.556, f: 0.278, g: 0.556, h: 0.556, i: 0.222,
  j: 0.222, k: 0.5, l: 0.222, m: 0.833, n: 0.556, o: 0.556, p: 0.556, q: 0.556, r: 0.333,
  s: 0.5, t: 0.278, u: 0.556, v: 0.5, w: 0.722, x: 0.5, y: 0.5, z: 0.5, ' ': 0.278,
};
const FONT_SIZE = 13;

function textWidthOf(text: string): number {
  let em = 0;
  for (const ch of text) em += EM[ch] ?? 0.6;
  return Math.ceil(em * FONT_SIZE * 1.1);
}

/**
 * A picture and its label on one light tile, as a data: URI with its size: what Blockly's item
 * dropdowns show, both on the block and in the menu (Blockly image options have no label).
 */
export function labelledIcon(item: string, height = 26): { src: string; width: number; height: number; alt: string } {
  const label = item ? itemLabel(item) : 'choose…';
  const textWidth = textWidthOf(label);
  const icon = height - 4;
  const width = icon + 10 + textWidth;
  const body = item ? iconBody(item) : UNKNOWN_BODY;
  const svg =
    `<svg xmlns="http://www.w3.org/2000/svg" width="${width}" height="${height}" viewBox="0 0 ${width} ${height}">` +
    `<rect x="0.5" y="0.5" width="${width - 1}" height="${height - 1}" rx="5" fill="#ffffff" stroke="#c9ced6"/>` +
    `<svg x="2" y="2" width="${icon}" height="${icon}" viewBox="0 0 32 32">${body}</svg>` +
    `<text x="${icon + 5}" y="${height / 2 + 4.5}" font-family="Arial, Helvetica, Liberation Sans, sans-serif" font-size="${FONT_SIZE}" fill="#1f2430">${label}</text>` +
    `</svg>`;
  return { src: dataUri(svg), width, height, alt: label };
}
