<?xml version="1.0" encoding="utf-8"?>
<rhubarbResult>
  <metadata>
    <soundFile>hello_mom.wav</soundFile>
    <duration>1.30</duration>
  </metadata>
  <mouthCues>
    <mouthCue start="0.00" end="0.20">X</mouthCue>
    <mouthCue start="0.20" end="0.36">C</mouthCue>
    <mouthCue start="0.36" end="0.46">H</mouthCue>
    <mouthCue start="0.46" end="0.54">E</mouthCue>
    <mouthCue start="0.54" end="0.62">F</mouthCue>
    <mouthCue start="0.62" end="0.70">X</mouthCue>
    <mouthCue start="0.70" end="0.80">A</mouthCue>
    <mouthCue start="0.80" end="0.98">D</mouthCue>
    <mouthCue start="0.98" end="1.10">A</mouthCue>
    <mouthCue start="1.10" end="1.30">X</mouthCue>
  </mouthCues>
</rhubarbResult>
