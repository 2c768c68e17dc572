// Page layout and helpers of the capsule report. Deterministic: no date, fonts
// embedded in the typst package only (the build passes ignore_system_fonts).

#let failed(what, reason) = block(
  width: 100%,
  inset: 8pt,
  radius: 2pt,
  stroke: 1.2pt + rgb("#b03a2e"),
  fill: rgb("#f6dcdc"),
)[*Failed in this build:* #what. #text(size: 0.9em)[#reason]]

// A reference to another section's element that may be absent from this build
// (custom section lists): the reference where it exists, the fallback text if not.
#let xref(target, fallback: [elsewhere in the report]) = context {
  if query(target).len() > 0 { ref(target) } else { fallback }
}

// The page of a labelled element. A floating figure's own location is where it was
// called in the flow, not where it landed; its body carries a marker <LABEL-page> that
// is laid out with it, and that marker's page is the figure's.
#let page-of(target) = context {
  let marker = query(label(str(target) + "-page"))
  if marker.len() > 0 { marker.first().location().page() } else { locate(target).page() }
}

#let remark(body) = block(
  width: 100%,
  inset: 8pt,
  radius: 2pt,
  stroke: 0.5pt + luma(160),
  fill: luma(246),
)[#body]

// Back matter after the references: headings lettered A, A.1, ... and counted afresh.
#let appendix(body) = {
  set heading(numbering: "A.1", supplement: [Appendix])
  counter(heading).update(0)
  body
}

#let report(
  title: "",
  subtitle: "",
  version: "",
  commit: "",
  date: "",
  mode: "",
  body,
) = {
  set document(title: title, author: "capsule", date: none)
  set page(
    paper: "a4",
    margin: (x: 2.2cm, top: 2.4cm, bottom: 2.4cm),
    numbering: "1",
    header: context {
      if counter(page).get().first() > 1 [
        #set text(size: 8pt, fill: luma(110))
        #title #h(1fr) capsule #version
      ]
    },
  )
  set text(font: "New Computer Modern", size: 10.5pt, lang: "en")
  set par(justify: true)
  set heading(numbering: "1.1")
  // Sections run on without page breaks and figures float to the top or bottom of a
  // page, as in a journal: no page is left half empty before a figure that does not fit.
  show heading.where(level: 1): it => block(above: 1.8em, below: 1em, text(size: 1.3em, it))
  set figure(placement: auto)
  show figure.where(kind: table): set figure(placement: none)
  set math.equation(numbering: "(1)")
  show figure.where(kind: table): set figure.caption(position: top)
  show table: set text(size: 9pt)
  set figure(gap: 0.8em)
  show figure: set block(breakable: false)
  // A table taller than what is left of a page continues on the next one (its header
  // repeated) rather than leaving a blank band above it; headers and cells never hyphenate.
  show figure.where(kind: table): set block(breakable: true)
  // ... but its caption (above it) never stays behind at the foot of a page.
  show figure.caption.where(kind: table): it => block(sticky: true, it)
  show table: set text(hyphenate: false)
  show link: set text(fill: rgb("#1f4e79"))

  align(center)[
    #v(1.5cm)
    #text(size: 20pt, weight: "bold")[#title]
    #v(0.6em)
    #text(size: 12pt)[#subtitle]
    #v(1.5em)
    capsule #version · commit #raw(commit) · #mode
    #v(0.3em)
    #date
  ]
  v(1cm)
  body
}
