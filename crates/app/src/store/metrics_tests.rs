//! The tests of `metrics.csv`: the headers as written over time, rows round-tripped,
//! and malformed lines refused.

use super::*;
use crate::store::Report;

/// The headers as they have been written: stages 1–3's today (stage 4's adds
/// `r_reacquire` and `reappeared`), and before `r_bonus`, before `actions`.
const HEADER: &str = "stage,episode,steps,reward,new_rows,epsilon,end,rows_total,\
explore,exploit,curious,r_new_row,r_motor,r_virtual,r_top_down,r_curiosity,r_penalty,\
limit,last_action,emphasis,goal,actions,r_bonus";
const HEADER_WITHOUT_BONUS: &str = "stage,episode,steps,reward,new_rows,epsilon,end,\
rows_total,explore,exploit,curious,r_new_row,r_motor,r_virtual,r_top_down,r_curiosity,\
r_penalty,limit,last_action,emphasis,goal,actions";
const HEADER_WITHOUT_ACTIONS: &str = "stage,episode,steps,reward,new_rows,epsilon,end,\
rows_total,explore,exploit,curious,r_new_row,r_motor,r_virtual,r_top_down,r_curiosity,\
r_penalty,limit,last_action,emphasis,goal";

#[test]
fn the_header_is_written_as_before_and_the_older_ones_still_read() {
    for stage in [Stage::One, Stage::Two, Stage::Three] {
        assert_eq!(columns_of(stage).join(","), HEADER);
    }
    assert_eq!(header(), format!("{HEADER},r_reacquire,reappeared"));
    assert_eq!(columns_of(Stage::Four).join(","), header());
    for h in [
        &header(),
        HEADER,
        HEADER_WITHOUT_BONUS,
        HEADER_WITHOUT_ACTIONS,
    ] {
        assert!(known_header(&h.split(',').collect::<Vec<_>>()), "{h}");
    }
    let short = HEADER_WITHOUT_ACTIONS.rsplit_once(',').unwrap().0;
    let swapped = HEADER.replace("r_motor,r_virtual", "r_virtual,r_motor");
    for h in [short, &swapped, &format!("{},r_more", header())] {
        assert!(!known_header(&h.split(',').collect::<Vec<_>>()), "{h}");
    }
}

#[test]
fn rows_are_written_as_before_and_read_back() {
    let header = columns_of(Stage::Two).join(",");
    let mut s = EpisodeSummary::new(3);
    (s.steps, s.reward, s.new_rows, s.epsilon) = (120, 12.0, 4, 0.123456);
    s.end = Some(EpisodeEnd::JointLimit);
    s.choices = [30, 60, 30];
    for (p, v) in Part::ALL
        .into_iter()
        .zip([4.0, 10.0, 8.0, 0.0, 0.0, -10.0, 0.5, 0.0])
    {
        s.terms[p] = v;
    }
    s.last_action = ActionId::new(12);
    s.limit = Some(JointLimit::PitchHigh);
    s.emphasis = Some(Emphasis::Distance);
    s.goals = marta_vocab::Goals {
        color: [217.0, 20.0, 15.0],
        distance: 1.5,
        region: marta_vocab::Region::Centre,
    };
    s.actions[0] = 100;
    (s.actions[11], s.actions[16]) = (15, 5);
    let row = MetricsRow::new(Stage::Two, &s, 99).unwrap();
    let mut w = MetricsWriter::new(Vec::new());
    w.write_header(Stage::Two).unwrap();
    w.write(&row).unwrap();
    let text = String::from_utf8(w.get_ref().clone()).unwrap();
    assert_eq!(
        text,
        format!(
            "{header}\n2,3,120,12,4,0.1235,joint-limit,99,0.2500,0.5000,0.2500,4,10,8,0,0,-10,pitch-high,12,distance,distance=1.500,100/0/0/0/0/0/0/0/0/0/0/15/0/0/0/0/5,0.5\n"
        )
    );
    let dir = std::env::temp_dir().join(format!("marta-metrics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("metrics.csv");
    std::fs::write(&p, &text).unwrap();
    let back = read(&p).unwrap();
    assert_eq!(back[0].summary().end, Some(EpisodeEnd::JointLimit));
    assert_eq!(back[0].summary().choices, [30, 60, 30]);
    assert_eq!(back[0].summary().actions, s.actions);
    assert_eq!(
        back[0],
        MetricsRow {
            epsilon: 0.1235,
            ..row.clone()
        }
    );
    assert_eq!(back[0].reward, 12.0);
    std::fs::write(
        &p,
        format!("{header}\n2,3,x,12,4,0.1,fell,9,0,0,0,0,0,0,0,0,0,,,,,,\n"),
    )
    .unwrap();
    let e = Report(&read(&p).unwrap_err()).to_string();
    assert!(e.contains("line 2 is malformed"), "{e}");
    std::fs::write(
        &p,
        format!("{header}\n2,3,1,12,4,0.1,fell,9,0,0,0,0,0,0,0,0,0,,,,,1/2,0\n"),
    )
    .unwrap();
    let e = Report(&read(&p).unwrap_err()).to_string();
    assert!(
        e.contains("line 2 is malformed") && e.contains("17 or 19 counts"),
        "{e}"
    );
    std::fs::write(&p, "a,b\n").unwrap();
    assert!(
        read(&p)
            .unwrap_err()
            .to_string()
            .contains("not a marta metrics file")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_written_before_the_bonus_column_reads_with_no_bonus() {
    let text = format!(
        "{HEADER_WITHOUT_BONUS}\n1,1,40,3.5,2,0.3000,max-steps,2,0.5000,0.5000,0.0000,1,2,0,0,0,0.5,,,,,{}\n",
        ["1"; ACTIONS].join("/")
    );
    let rows = parse(text.as_bytes(), Path::new("old.csv")).unwrap();
    assert_eq!(rows[0].actions, Some([1; ACTIONS]));
    let column = |c: &str| Part::ALL.into_iter().find(|p| p.column() == c).unwrap();
    let read = |c: &str| rows[0].terms[column(c)];
    let got = ["r_new_row", "r_motor", "r_penalty", "r_bonus"].map(read);
    assert_eq!(got, [1.0, 2.0, 0.5, 0.0]);
    let bad = text.replace(",0.5,", ",half,");
    let e = Report(&parse(bad.as_bytes(), Path::new("old.csv")).unwrap_err()).to_string();
    assert!(
        e.contains("line 2 is malformed: column r_penalty: `half`: invalid float literal"),
        "{e}"
    );
}

#[test]
fn a_file_written_before_the_actions_column_reads_with_the_actions_unknown() {
    let text = format!(
        "{HEADER_WITHOUT_ACTIONS}\n1,1,40,3.5,2,0.3000,max-steps,2,0.5000,0.5000,0.0000,1,2,0,0,0,0.5,,,,\n"
    );
    let rows = parse(text.as_bytes(), Path::new("old.csv")).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!((rows[0].steps, rows[0].actions), (40, None));
    assert_eq!(rows[0].summary().actions, [0; ACTIONS]);
}
