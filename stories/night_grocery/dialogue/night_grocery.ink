// A slice of life at the night grocery -- the lines (Ink, inkle's narrative language).
//
// Compiled to night_grocery.json by inkjs's compiler (tools/ink/compile.sh); played by
// the director's Ink player (director/ink_dialogue.py) one knot at a time, when the
// scenario (behaviours/scenario.hpts) calls say("KNOT").  Stage directions are tags:
//   #speaker: NAME   who says the line (jean, sara, caller)   -- drives the dialogue cameras
//   #look: TARGET    where the speaker looks while saying it (an actor or an object)
//   #shot: KIND      close (over the shoulder, the default) or wide (the side two-shot)
//   #wait: SECONDS   a pause after the line (default: from the text's length)
//   #ending: NAME    the story's ending, decided by the dialogue's state
// The story parameters (story.yaml `parameters`) are bound to the globals of the same
// name before the first line; the scenario sets the others (phone_* ones).

VAR sara_pregnant = true
VAR mistress = false
VAR jean_shy = 0.1
VAR sara_shy = 0.8
VAR phone_at_shop = false
VAR missed_call = false
VAR call_at_home = false
VAR sara_doubts = false
VAR told_baby = false
VAR told_mum = false

=== shop_talk ===
Good evening. Just these, please. #speaker: jean #look: sara #shot: wide
Cookies at this hour? #speaker: sara #look: cookies
I work nights too. We keep the same hours, you and I. #speaker: jean #look: sara
{sara_shy > 0.5:
    I... I noticed. You come in every Tuesday. #speaker: sara #look: till
- else:
    I know. Every Tuesday, same packet. #speaker: sara #look: jean
}
That's two euros twenty. #speaker: sara #look: till
Keep the change. Are you free when your shift ends? #speaker: jean #look: sara #wait: 1.2
{sara_shy > 0.5:
    Maybe. Yes. #speaker: sara #look: till #shot: wide
- else:
    I thought you'd never ask. #speaker: sara #look: jean #shot: wide
}
-> END

=== shop_phone ===
{mistress:
    Night grocery, good evening. #speaker: sara #look: till
    Is Jean there? Tell him I'm waiting for his call. #speaker: caller
    ~ sara_doubts = true
    ~ phone_at_shop = true
    She hangs up... Someone was asking for you. #speaker: sara #look: jean #wait: 1.0
- else:
    Night grocery, good evening... No, sir, wrong number. Goodnight. #speaker: sara #look: till
    ~ phone_at_shop = true
}
-> END

=== home_chat ===
To us. #speaker: jean #look: sara #shot: wide
{sara_pregnant:
    Not for me, I'll keep to juice. #speaker: sara #look: glass_sara
    Juice? You? #speaker: jean #look: sara
    Jean... I'm expecting a baby. #speaker: sara #look: jean #wait: 1.5
    ~ told_baby = true
    A baby! #speaker: jean #look: sara #shot: wide
- else:
    To a quiet night, for once. #speaker: sara #look: jean
    No customers, no cookies. #speaker: jean #look: glass_jean
}
{missed_call:
    There's a message on the machine. #speaker: sara #look: phone #shot: wide
}
-> END

=== answering_machine ===
{mistress:
    Jean, it's me. You didn't call. Don't make me come over. #speaker: caller #wait: 1.0
    ~ sara_doubts = true
- else:
    Jean, it's your mother. Call me back, darling. #speaker: caller #wait: 0.6
}
-> END

=== home_phone ===
~ call_at_home = true
Hello? #speaker: jean #look: handset
{mistress:
    You said you'd leave her. I'm not waiting any longer. #speaker: caller
    Not now. I can't talk now. #speaker: jean #look: phone #wait: 0.8
    ~ sara_doubts = true
- else:
    It's your mother, darling. Are you eating properly? #speaker: caller
    Yes, mum. Sara is here. #speaker: jean #look: sara
    {told_baby:
        Mum... you're going to be a grandmother. #speaker: jean #look: sara #wait: 1.0
        ~ told_mum = true
    }
}
-> END

=== after_call ===
{sara_doubts:
    Who was that, Jean? #speaker: sara #look: jean #shot: wide
    {sara_pregnant:
        Nobody. Nobody important. #speaker: jean #look: floor #shot: wide
        I'm carrying your child and you lie to me. #speaker: sara #look: jean #wait: 1.2 #shot: wide
    - else:
        Nobody. Nobody important. #speaker: jean #look: floor #shot: wide
        Then why won't you look at me? #speaker: sara #look: jean #wait: 1.2 #shot: wide
    }
- else:
    Your mother? #speaker: sara #look: jean #shot: wide
    Who else would call at this hour? #speaker: jean #look: sara #shot: wide
    // the call cut her short before she told him: she tells him now
    {sara_pregnant && not told_baby:
        Jean... what I wanted to tell you. I'm expecting a baby. #speaker: sara #look: jean #wait: 1.5
        ~ told_baby = true
        A baby! #speaker: jean #look: sara #shot: wide
    }
}
-> END

=== let_it_ring ===
// the phone rings once the ending is decided: nobody gets up
Let it ring. Not tonight. #speaker: jean #look: sara
-> END

=== ending ===
{
- sara_doubts && call_at_home:
    #ending: doubt
- sara_doubts:
    Whoever she is, Jean, I won't share you. #speaker: sara #look: jean #shot: wide #ending: confrontation
- told_mum:
    #ending: good_news
- told_baby:
    #ending: family
- else:
    #ending: quiet_evening
}
-> END
